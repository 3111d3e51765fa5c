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

The update is one numba kernel, :func:`_update`, a loop over the batch's rows that advances
the state arrays in place (README, deviation 12: compiled floats).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numba import njit

from ..checks import nonneg, open_unit, positive
from .discrete import decay
from .kinematics import wrap_1
from .switching import sgn_1, sgn_pow_1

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
        self.mu = np.empty((n, 3))
        c = self.cfg
        for j in range(3):  # μ(σ = 0), by the same kernel as the update's
            self.mu[:, j] = _mu(0.0, c.c1, c.c2, c.alpha1, c.kd, c.delta)
        self.s = np.zeros((n, 3))
        self._theta = q0[:, 2].astype(float).copy()
        self._started = False
        self._switch = np.zeros((n, 3))  # (k_s + β̂) sgn(s) of the last tick

    def update(self, q: Array, u_applied: Array) -> tuple[Array, Array]:
        c = self.cfg
        d_hat_dot = _update(q, u_applied, self._started, self.h, c.c1, c.c2, c.alpha1, c.kd,
                            c.lambda1, c.lambda2, c.lambda3, c.ks, c.delta, self._a0,
                            self._a2, self._a3, self.z, self.zeta, self.d_hat, self.beta_hat,
                            self.sigma, self.mu, self.s, self._theta, self._switch)
        self._started = True
        return self.d_hat.copy(), d_hat_dot


@njit(cache=True, inline="always")
def _mu(sigma: float, c1: float, c2: float, alpha1: float, kd: float, delta: float) -> float:
    """``μ = −c1 σ − c2 sgn^α1(σ) − k_d sgn(σ)`` of one channel."""
    return -c1 * sigma - c2 * sgn_pow_1(sigma, alpha1, delta) - kd * sgn_1(sigma, delta)


@njit(cache=True)
def _update(q, u, started, h, c1, c2, alpha1, kd, l1, l2, l3, ks, delta, a0, a2, a3,
            z, zeta, d_hat, beta_hat, sigma_prev, mu, s, theta, switch):  # noqa: ANN001
    """One update of every run, the state arrays advanced in place; returns ``d̂̇``."""
    n = q.shape[0]
    d_hat_dot = np.empty((n, 3))
    for i in range(n):
        if started:
            # propagate k-1 -> k with the applied input (held) and the k-1 switching terms
            tu0 = u[i, 0] * np.cos(theta[i])
            tu1 = u[i, 0] * np.sin(theta[i])
            s_norm = np.sqrt(s[i, 0] * s[i, 0] + s[i, 1] * s[i, 1] + s[i, 2] * s[i, 2])
            for j in range(3):
                target = zeta[i, j] + l1 * sigma_prev[i, j] - switch[i, j] / l2
                tu = tu0 if j == 0 else (tu1 if j == 1 else u[i, 1])
                z[i, j] = z[i, j] + h * (tu + mu[i, j])
                zeta[i, j] = a0 * zeta[i, j] + (1.0 - a0) * mu[i, j]
                d_hat[i, j] = a2 * d_hat[i, j] + (1.0 - a2) * target
            beta_hat[i] = a3 * beta_hat[i] + (1.0 - a3) * s_norm / l3
        for j in range(3):
            sig = z[i, j] - q[i, j]
            if j == 2:  # a measured heading may be wrapped
                sig = wrap_1(sig)
            sig_dot = (sig - sigma_prev[i, j]) / h if started else 0.0
            sigma_prev[i, j] = sig
            mu[i, j] = _mu(sig, c1, c2, alpha1, kd, delta)
            s[i, j] = sig_dot + l1 * sig
            # (k_s + β̂) sgn(s) at tick k: in d̂̇ now, held over the next period's update
            switch[i, j] = (ks + beta_hat[i]) * sgn_1(s[i, j], delta)
            d_hat_dot[i, j] = l2 * (zeta[i, j] + l1 * sig - d_hat[i, j]) - switch[i, j]
        theta[i] = q[i, 2]
    return d_hat_dot
