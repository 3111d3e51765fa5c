"""What every tracking controller shares: the output record and the planar → unicycle step.

All three controllers (PPC, SMC, PID) have the paper's backstepping structure:

1. shape a planar velocity command ``m = [m1, m2]`` from the x/y errors (eq. (30) for PPC);
2. turn it into ``v = ‖m‖`` and ``φ = atan2(m2, m1)`` (eq. (31), erratum: ``atan2``, with
   ``φ`` unwrapped so it is continuous);
3. make ``θ`` track ``φ`` with an ω law that contains ``φ̇`` (eq. (34) for PPC).

``φ̇`` (the paper does not say how) comes from :class:`HeadingShaper` in one of two documented ways:

* ``analytic`` (default): ``φ̇ = (m1 ṁ2 − m2 ṁ1) / ‖m‖²``, where each controller supplies
  ``ṁ`` by the chain rule along its own nominal step-1 closed loop;
* ``filter``: a first-order dirty derivative of the unwrapped ``φ`` with time constant
  ``τ``, discretised exactly: ``φ_f⁺ = φ + (φ_f − φ) e^{−h/τ}``, ``φ̇ = (φ − φ_f)/τ``.

When ``‖m‖`` is below ``m_min`` (10 cm/s) the direction is undefined (the robot is at rest at
the start or end of a path, say): ``φ`` is then held, ``φ̇ = 0`` and ``v`` is the projection
``m · [cos φ, sin φ]`` of the command on the held heading instead of ``‖m‖`` (so a robot
that overshot its goal backs up a little instead of creeping on; deviation from eq. (31)).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from .kinematics import unwrap_towards
from .reference import RefSample

Array = np.ndarray


@dataclass(frozen=True)
class ControlOutput:
    """One control tick (batched): the command and what the metrics need."""

    u: Array  # (N, 2) commanded [v, ω]
    e: Array  # (N, 3) tracking error [x − x_d, y − y_d, wrap(θ − φ)]
    phi: Array  # (N,) virtual heading φ (continuous)
    phi_dot: Array  # (N,)
    m: Array  # (N, 2) planar velocity command
    # per-tick values the trace records under their names, (N,) each (the NMPC's solve
    # time, iterations and fallbacks); none for the backstepping controllers
    extras: dict[str, Array] = field(default_factory=dict)


class Controller(Protocol):
    name: str

    def reset(self, q0: Array) -> None: ...

    def __call__(
        self, t: float, q: Array, ref: RefSample, d_hat: Array, d_hat_dot: Array
    ) -> ControlOutput: ...


PHI_DOT_MODES = ("analytic", "filter")


def model_error_rate(q: Array, u: Array, d_hat: Array, ref: RefSample) -> Array:
    """Model estimate of the planar error rate: ``ė = [v cos θ, v sin θ] + d̂_xy − ṗ_d``."""
    th = q[:, 2]
    return np.stack([u[:, 0] * np.cos(th), u[:, 0] * np.sin(th)], 1) + d_hat[:, :2] - ref.v


class HeadingShaper:
    """``m, ṁ ↦ v, φ, φ̇`` (eq. (31) with a continuous ``φ`` and a documented ``φ̇``)."""

    def __init__(self, h: float, mode: str = "analytic", tau: float = 0.02, m_min: float = 0.1):
        if mode not in PHI_DOT_MODES:
            raise ValueError(f"phi_dot must be one of {PHI_DOT_MODES}, got {mode!r}")
        self.h, self.mode, self.tau, self.m_min = h, mode, tau, m_min
        self._a = float(np.exp(-h / tau))

    def reset(self, q0: Array) -> None:
        self.phi = q0[:, 2].astype(float).copy()
        self.phi_f = self.phi.copy()
        self._first = True

    def __call__(self, m: Array, m_dot: Array) -> tuple[Array, Array, Array]:
        n2 = np.sum(m * m, axis=1)
        ok = n2 > self.m_min**2
        raw = np.arctan2(m[:, 1], m[:, 0])
        phi = np.where(ok, unwrap_towards(raw, self.phi), self.phi)
        if self.mode == "analytic":
            phi_dot = np.where(
                ok, (m[:, 0] * m_dot[:, 1] - m[:, 1] * m_dot[:, 0]) / np.maximum(n2, 1e-300), 0.0
            )
        else:
            if self._first:
                self.phi_f = phi.copy()
            phi_dot = (phi - self.phi_f) / self.tau
            self.phi_f = phi + (self.phi_f - phi) * self._a
        self._first = False
        self.phi = phi
        v = np.where(ok, np.sqrt(n2), m[:, 0] * np.cos(phi) + m[:, 1] * np.sin(phi))
        return v, phi, phi_dot
