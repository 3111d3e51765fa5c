"""Adaptive sliding-mode disturbance observer (ASMDOB), eqs. (6)–(15) of the paper.

Continuous-time law::

    σ = z − q                                                        (6)
    ż = T u − c1 σ − c2 sgn^α1(σ) − k_d sgn(σ)                        (8)
    μ = −c1 σ − c2 sgn^α1(σ) − k_d sgn(σ),   λ0 ζ̇ + ζ = μ            (11)
    s = σ̇ + λ1 σ
    d̂̇ = λ2 (ζ + λ1 σ − d̂) − (k_s + β̂) sgn(s)                          (12)
    β̂̇ = −λ3 β̂ + ‖s‖                                                   (14)

Under sliding (``σ → 0``) the equivalent value of ``μ`` is ``d_v``, so ``ζ`` is a filtered
disturbance estimate that ``d̂`` tracks. ``β̂`` is a scalar (the paper's ``‖s‖`` is the norm
over the three channels). Design conditions of the paper: ``k_d ≥ max‖d̄_v‖``, ``λ2 > 0``,
``k_s ≥ λ2 ‖s − d̃_v‖``, ``0 < α1 < 1``.

Discretisation at the control period ``h`` (deviations, named):

* ``z`` — explicit Euler with ``T(θ_{k−1}) u_{k−1}`` and ``μ_{k−1}`` held; the ``−c1 σ``
  loop is stable for ``c1 h < 2`` (checked by the config), the sign term chatters with
  amplitude ``k_d h``;
* ``ζ``, ``d̂``, ``β̂`` — exact for their linear parts (``e^{−h/λ0}``, ``e^{−λ2 h}``,
  ``e^{−λ3 h}``), with the switching and driving terms held over the period, so any gain is
  stable (the paper is in continuous time);
* ``σ̇`` in ``s`` is not measurable (``q̇`` is unknown); it is the backward difference
  ``(σ_k − σ_{k−1}) / h``;
* ``σ_3`` is wrapped to ``[−π, π)`` because a measured heading may be wrapped;
* ``delta > 0`` replaces every ``sgn`` by ``tanh(·/δ)`` (boundary layer; 0 = exact).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..checks import nonneg, open_unit, positive
from .discrete import decay
from .kinematics import T_times_u, wrap_angle
from .switching import sgn, sgn_pow

Array = np.ndarray


@dataclass
class ASMDOBConfig:
    """Gains of eqs. (8)–(14)."""

    c1: float = field(default=20.0, metadata={"help": "c1 > 0, linear sliding gain (c1*h < 2)"})
    c2: float = field(default=2.0, metadata={"help": "c2 > 0, finite-time gain"})
    alpha1: float = field(default=0.5, metadata={"help": "alpha1 in (0, 1)"})
    kd: float = field(default=1.0, metadata={"help": "k_d >= max |d_v| (switching gain)"})
    lambda0: float = field(default=0.02, metadata={"help": "lambda0 > 0, filter time constant s"})
    lambda1: float = field(default=5.0, metadata={"help": "lambda1 > 0, s = sigma_dot + l1 sigma"})
    lambda2: float = field(default=200.0, metadata={"help": "lambda2 > 0, estimate rate 1/s"})
    ks: float = field(default=0.1, metadata={"help": "k_s >= 0, robust gain on sgn(s)"})
    lambda3: float = field(default=10.0, metadata={"help": "lambda3 > 0, beta_hat leakage"})
    delta: float = field(default=0.0, metadata={"help": "boundary layer of sgn (0 = exact)"})

    def __post_init__(self) -> None:
        self.check()

    def check(self, prefix: str = "asmdob.") -> None:
        """Signs of the gains (the ``c1 h < 2`` stability condition needs ``h``: the
        scenario checks it)."""
        for name in ("c1", "c2", "kd", "lambda0", "lambda1", "lambda2", "lambda3"):
            positive(prefix + name, getattr(self, name))
        open_unit(prefix + "alpha1", self.alpha1)
        for name in ("ks", "delta"):
            nonneg(prefix + name, getattr(self, name))


class ASMDOB:
    """Batched ASMDOB advanced at the control period ``h``."""

    name = "asmdob"

    def __init__(self, cfg: ASMDOBConfig, h: float) -> None:
        self.cfg = cfg
        self.h = float(h)
        self._a0 = decay(1.0 / cfg.lambda0, h)
        self._a2 = decay(cfg.lambda2, h)
        self._a3 = decay(cfg.lambda3, h)

    def reset(self, q0: Array) -> None:
        n = q0.shape[0]
        self.z = q0.astype(float).copy()
        self.zeta = np.zeros((n, 3))
        self.d_hat = np.zeros((n, 3))
        self.beta_hat = np.zeros(n)
        self.sigma = np.zeros((n, 3))
        self.mu = self._mu(self.sigma)
        self.s = np.zeros((n, 3))
        self._theta = q0[:, 2].astype(float).copy()
        self._started = False
        self._switch: Array  # (k_s + β̂) sgn(s) of the last tick, set by update()

    def _mu(self, sigma: Array) -> Array:
        c = self.cfg
        return (
            -c.c1 * sigma
            - c.c2 * sgn_pow(sigma, c.alpha1, c.delta)
            - c.kd * sgn(sigma, c.delta)
        )

    def update(self, q: Array, u_applied: Array) -> tuple[Array, Array]:
        c, h = self.cfg, self.h
        if self._started:
            # propagate k-1 -> k with the applied input (held) and the k-1 switching terms
            target = self.zeta + c.lambda1 * self.sigma - self._switch / c.lambda2
            self.z = self.z + h * (T_times_u(self._theta, u_applied) + self.mu)
            self.zeta = self._a0 * self.zeta + (1.0 - self._a0) * self.mu
            self.d_hat = self._a2 * self.d_hat + (1.0 - self._a2) * target
            s_norm = np.sqrt((self.s * self.s).sum(axis=1))  # = np.linalg.norm(axis=1)
            self.beta_hat = self._a3 * self.beta_hat + (1.0 - self._a3) * s_norm / c.lambda3
        sigma = self.z - q
        sigma[:, 2] = wrap_angle(sigma[:, 2])
        sigma_dot = (sigma - self.sigma) / h if self._started else np.zeros_like(sigma)
        self.sigma = sigma
        self.mu = self._mu(sigma)
        self.s = sigma_dot + c.lambda1 * sigma
        self._theta = q[:, 2].astype(float).copy()
        self._started = True
        # (k_s + β̂) sgn(s) at tick k: in d̂̇ now, held over the next period's update
        self._switch = (c.ks + self.beta_hat)[:, None] * sgn(self.s, c.delta)
        d_hat_dot = c.lambda2 * (self.zeta + c.lambda1 * sigma - self.d_hat) - self._switch
        return self.d_hat.copy(), d_hat_dot
