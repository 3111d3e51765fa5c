"""PID and SMC baselines with the PPC's structure (planar velocity → ``(v, φ)`` → heading).

The paper names PID and SMC but gives neither law nor gains (the paper gives none). Both
are written here with the same three steps as the PPC (:mod:`atcr_mj.control.controller`),
with ``e = [x − x_d, y − y_d]``, ``e_3 = wrap(θ − φ)`` and the observer's ``d̂`` subtracted
(``d̂ = 0`` with ``--observer none``, the paper's setting for the baselines).

PID (integrals by forward Euler at the control period, clamped to ``±i_max``; ``ė`` by a
first-order filtered difference with time constant ``tau_d``)::

    m   = ṗ_d − k_p e − k_i ∫e − k_d ė_f − d̂_xy
    ω   = φ̇ − k_p,θ e_3 − k_i,θ ∫e_3 − k_d,θ ė_3,f − d̂_3

SMC (integral sliding surface ``S = e + λ ∫e`` and the reaching law
``Ṡ = −k S − K sgn(S)``, with optional boundary layer ``δ``)::

    m   = ṗ_d − λ e − k S − K sgn(S) − d̂_xy
    ω   = φ̇ − λ e_3 − k S_3 − K_θ sgn(S_3) − d̂_3

For the analytic ``φ̇`` each law supplies ``ṁ`` by the chain rule with the model's error rate
``ė = T(θ) u_{k−1} + d̂ − ṗ_d`` (as the PPC; PID: the derivative of the D term is neglected).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..checks import choice, nonneg, positive
from .controller import PHI_DOT_MODES, ControlOutput, HeadingShaper, model_error_rate
from .kinematics import wrap_angle
from .reference import RefSample
from .switching import sgn

Array = np.ndarray


@dataclass
class PIDConfig:
    kp: float = field(default=4.0, metadata={"help": "proportional gain (x, y)"})
    ki: float = field(default=16.0, metadata={"help": "integral gain (x, y)"})
    kd: float = field(default=0.0, metadata={"help": "derivative gain (x, y)"})
    kp_theta: float = field(default=20.0, metadata={"help": "proportional gain (heading)"})
    ki_theta: float = field(default=1.0, metadata={"help": "integral gain (heading)"})
    kd_theta: float = field(default=0.0, metadata={"help": "derivative gain (heading)"})
    tau_d: float = field(default=0.02, metadata={"help": "derivative filter time constant (s)"})
    i_max: float = field(default=1.0, metadata={"help": "integrator clamp (anti-windup)"})
    phi_dot: str = field(default="analytic", metadata={"help": "analytic | filter"})
    phi_dot_tau: float = field(default=0.02, metadata={"help": "filter time constant (s)"})

    def __post_init__(self) -> None:
        self.check()

    def check(self, prefix: str = "pid.") -> None:
        for name in ("kp", "ki", "kd", "kp_theta", "ki_theta", "kd_theta"):
            nonneg(prefix + name, getattr(self, name))
        for name in ("tau_d", "i_max", "phi_dot_tau"):
            positive(prefix + name, getattr(self, name))
        choice(prefix + "phi_dot", self.phi_dot, PHI_DOT_MODES)


@dataclass
class SMCConfig:
    lam: float = field(default=2.0, metadata={"help": "lambda, integral weight of the surface"})
    k: float = field(default=8.0, metadata={"help": "linear reaching gain"})
    K: float = field(default=0.3, metadata={"help": "switching gain (x, y) >= disturbance bound"})
    K_theta: float = field(default=0.2, metadata={"help": "switching gain (heading)"})
    delta: float = field(default=0.0, metadata={"help": "boundary layer of sgn (0 = exact)"})
    phi_dot: str = field(default="analytic", metadata={"help": "analytic | filter"})
    phi_dot_tau: float = field(default=0.02, metadata={"help": "filter time constant (s)"})

    def __post_init__(self) -> None:
        self.check()

    def check(self, prefix: str = "smc.") -> None:
        for name in ("lam", "k", "K", "K_theta", "delta"):
            nonneg(prefix + name, getattr(self, name))
        positive(prefix + "phi_dot_tau", self.phi_dot_tau)
        choice(prefix + "phi_dot", self.phi_dot, PHI_DOT_MODES)


class PID:
    """Batched PID of the PPC's structure."""

    name = "pid"

    def __init__(self, cfg: PIDConfig, h: float) -> None:
        self.cfg, self.h = cfg, h
        self.shaper = HeadingShaper(h, cfg.phi_dot, cfg.phi_dot_tau)
        self._a = float(np.exp(-h / cfg.tau_d))

    def reset(self, q0: Array) -> None:
        n = q0.shape[0]
        self.shaper.reset(q0)
        self.I = np.zeros((n, 3))
        self.e_prev: Array | None = None
        self.ed_f = np.zeros((n, 3))
        self.u_prev: Array | None = None

    def _filtered_rate(self, e: Array) -> Array:
        if self.e_prev is not None:
            raw = (e - self.e_prev) / self.h
            raw[:, 2] = wrap_angle(e[:, 2] - self.e_prev[:, 2]) / self.h
            self.ed_f = self._a * self.ed_f + (1 - self._a) * raw
        self.e_prev = e.copy()
        return self.ed_f

    def __call__(
        self, t: float, q: Array, ref: RefSample, d_hat: Array, d_hat_dot: Array
    ) -> ControlOutput:
        c, h = self.cfg, self.h
        e_xy = q[:, :2] - ref.p
        ed = self.ed_f
        m = ref.v - c.kp * e_xy - c.ki * self.I[:, :2] - c.kd * ed[:, :2] - d_hat[:, :2]
        e_dot = m + d_hat[:, :2] - ref.v if self.u_prev is None else model_error_rate(
            q, self.u_prev, d_hat, ref)
        m_dot = ref.a - c.kp * e_dot - c.ki * e_xy - d_hat_dot[:, :2]
        v, phi, phi_dot = self.shaper(m, m_dot)
        e = np.concatenate([e_xy, wrap_angle(q[:, 2] - phi)[:, None]], axis=1)
        ed = self._filtered_rate(e)
        w = (
            phi_dot
            - c.kp_theta * e[:, 2]
            - c.ki_theta * self.I[:, 2]
            - c.kd_theta * ed[:, 2]
            - d_hat[:, 2]
        )
        self.I = np.clip(self.I + h * e, -c.i_max, c.i_max)
        self.u_prev = np.stack([v, w], axis=1)
        return ControlOutput(np.stack([v, w], axis=1), e, phi, phi_dot, m)


class SMC:
    """Batched integral sliding-mode controller of the PPC's structure."""

    name = "smc"

    def __init__(self, cfg: SMCConfig, h: float) -> None:
        self.cfg, self.h = cfg, h
        self.shaper = HeadingShaper(h, cfg.phi_dot, cfg.phi_dot_tau)

    def reset(self, q0: Array) -> None:
        self.shaper.reset(q0)
        self.I = np.zeros((q0.shape[0], 3))
        self.u_prev: Array | None = None

    def __call__(
        self, t: float, q: Array, ref: RefSample, d_hat: Array, d_hat_dot: Array
    ) -> ControlOutput:
        c = self.cfg
        e_xy = q[:, :2] - ref.p
        S = e_xy + c.lam * self.I[:, :2]
        m = ref.v - c.lam * e_xy - c.k * S - c.K * sgn(S, c.delta) - d_hat[:, :2]
        e_dot = m + d_hat[:, :2] - ref.v if self.u_prev is None else model_error_rate(
            q, self.u_prev, d_hat, ref)
        S_dot = e_dot + c.lam * e_xy
        m_dot = ref.a - c.lam * e_dot - c.k * S_dot - d_hat_dot[:, :2]
        v, phi, phi_dot = self.shaper(m, m_dot)
        e = np.concatenate([e_xy, wrap_angle(q[:, 2] - phi)[:, None]], axis=1)
        S3 = e[:, 2] + c.lam * self.I[:, 2]
        w = phi_dot - c.lam * e[:, 2] - c.k * S3 - c.K_theta * sgn(S3, c.delta) - d_hat[:, 2]
        self.I = self.I + self.h * e
        self.u_prev = np.stack([v, w], axis=1)
        return ControlOutput(np.stack([v, w], axis=1), e, phi, phi_dot, m)
