"""Prescribed-performance backstepping controller, eqs. (19)–(34) of the paper.

Error ``e = q − q_d`` with ``q_d = [x_d, y_d, φ]`` and the funnel transform of
:mod:`atcr_mj.control.funnel`. Step 1, eq. (30) (``d̂`` from the observer)::

    m_i = ẋ_d,i + Λ_i⁻¹ [−φ_i − k1 η_i − k2 sgn^p(η_i) − k3 sgn(η_i)] − d̂_i,   i = 1, 2

then ``v = ‖m‖``, ``φ = atan2(m2, m1)`` (eq. (31), erratum: atan2). Step 2, eq. (34)::

    ω = φ̇ − d̂_3 + Λ_3⁻¹ [−φ_3 − k1 η_3 − k2 sgn^p(η_3) − k3' sgn(η_3)],   e_3 = wrap(θ − φ).

Errata and choices (README, "Deviations"):

* ``Λ_i = ε_i ρ_i / (ε_i² ρ_i² − e_i²)`` (erratum); eq. (28)'s last term is ``η_2 d̃_v2``
  (erratum). Substituting eq. (30) into (26) actually leaves ``η_i Λ_i d̃_vi``, so the
  robustness condition on ``k3`` is ``k3 > Λ_i |d̃_vi|``; the code does not depend on it.
* Heading gains ``k1_theta``, ``k2_theta`` default to 0, meaning "the same as ``k1``, ``k2``"
  as in eq. (34); a faster heading loop can be set (the paper assumes θ = φ in step 1).
* ``φ̇`` (item 5): analytic by default. Inside the funnel ``Λ_i⁻¹ = ερ − e²/(ερ)`` and
  ``−Λ_i⁻¹ φ_i = ρ̇ e / ρ``, so with ``H(η) = k1 η + k2 sgn^p η + k3 sgn η``::

      ṁ_i = ẍ_d,i + d/dt(ρ̇ e/ρ) − (d/dt Λ_i⁻¹) H − Λ_i⁻¹ H'(η) η̇ − d̂̇_i,
      η̇_i = φ_i + Λ_i ė_i,

  with the model's estimate of the actual error rate ``ė = T(θ) u_{k−1} + d̂ − ṗ_d`` (the
  previous command, held; first tick: the nominal loop ``ė = Λ⁻¹[−Φ − H]``), unless
  ``e_dot`` is given. ``|η|^(p−1)`` in ``H'`` is floored at ``eta_floor``.
* Funnel exit: the funnel's ``saturate`` policy; outputs stay finite.

Option ``ppc.form = barrier`` (a deviation of the harness, not of the paper; derivation in
``docs/barrier-ppc.md``). The paper's laws premultiply the feedback ``H`` by
``Λ_i⁻¹ = ε_i ρ_i (1 − r_i²)``, so the correction vanishes at the funnel boundary and the
funnel holds only while ``|d̃_i| ≲ 0.45 k1 ε_i ρ_i``. The barrier form keeps the paper's
feed-forward ``−Λ_i⁻¹ φ_i = ρ̇_i e_i / ρ_i`` and drops the factor ``(1 − r_i²)`` from the
feedback::

    m_i = ẋ_d,i − d̂_i + ρ̇_i e_i / ρ_i − ε_i ρ_i H_i(η_i),                 i = 1, 2
    ω   = φ̇ − d̂_3 + ρ̇_3 e_3 / ρ_3 − ε_3 ρ_3 H_3(η_3),

so that ``η̇_i = Λ_i (d̃_i − ε_i ρ_i H_i(η_i))`` and ``|η_i| ≤ max(|η_i(0)|, sup|d̃_i| /
(k1 ε_i ρ_i∞))``: ``|e_i| < ε_i ρ_i`` for any bounded ``d̃`` in continuous time without input
limits (with the exit clip below: for ``|d̃_i| < ε_i ρ_i H(artanh r_max)``, ≈ 4× the paper
form's bound). Near the centre line (``r → 0``) it is the paper's law to first order. Its
analytic ``ṁ``::

    ṁ_i = ẍ_d,i + d/dt(ρ̇ e/ρ) − ε ρ̇ H − ε ρ H'(η) η̇ − d̂̇_i,   η̇_i = φ_i + Λ_i ė_i,

with the same ``ė`` as above (first tick: the barrier loop's nominal
``ė = ρ̇ e/ρ − ερ H``). The exit policy is the same: ``r`` clipped to ``±r_max`` (then
``η̇ = 0``), so ``η ≤ artanh r_max`` and every term stays finite.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..checks import choice, nonneg, open_unit, positive
from .controller import PHI_DOT_MODES, ControlOutput, HeadingShaper, model_error_rate
from .funnel import Funnel, FunnelState
from .kinematics import wrap_angle
from .reference import RefSample
from .switching import d_sgn, d_sgn_pow, sgn, sgn_pow

Array = np.ndarray

PPC_FORMS = ("paper", "barrier")


@dataclass
class PPCConfig:
    """Gains of eqs. (30) and (34)."""

    k1: float = field(default=5.0, metadata={"help": "k1 > 0, linear gain on eta"})
    k2: float = field(default=0.5, metadata={"help": "k2 > 0, finite-time gain on sgn^p(eta)"})
    p: float = field(default=0.5, metadata={"help": "p in (0, 1)"})
    k3: float = field(default=0.05, metadata={"help": "k3 > 0, switching gain (x, y)"})
    k3_theta: float = field(default=0.05, metadata={"help": "k3' > 0, switching gain (theta)"})
    k1_theta: float = field(default=100.0, metadata={"help": "heading k1 (0 = same as k1)"})
    k2_theta: float = field(default=0.0, metadata={"help": "heading k2 (0 = same as k2)"})
    delta: float = field(default=0.0, metadata={"help": "boundary layer of sgn (0 = exact)"})
    phi_dot: str = field(default="analytic", metadata={"help": "analytic | filter"})
    phi_dot_tau: float = field(default=0.02, metadata={"help": "filter time constant (s)"})
    eta_floor: float = field(default=1e-3, metadata={"help": "floor of |eta| in d sgn^p"})
    form: str = field(default="paper", metadata={
        "help": "paper (eqs. 30, 34: feedback times Lambda^-1, vanishes at the funnel "
                "boundary) | barrier (feedback times eps*rho: the funnel is invariant for "
                "any bounded estimate error; a harness option, docs/barrier-ppc.md)"})

    def __post_init__(self) -> None:
        self.check()

    def check(self, prefix: str = "ppc.") -> None:
        for name in ("k1", "k2", "k3", "k3_theta", "phi_dot_tau", "eta_floor"):
            positive(prefix + name, getattr(self, name))
        for name in ("k1_theta", "k2_theta", "delta"):  # 0 = "same as k1/k2" / exact sgn
            nonneg(prefix + name, getattr(self, name))
        open_unit(prefix + "p", self.p)
        choice(prefix + "phi_dot", self.phi_dot, PHI_DOT_MODES)
        choice(prefix + "form", self.form, PPC_FORMS)


def _H(eta: Array, k1: Array, k2: Array, k3: Array, p: float, delta: float) -> Array:
    return k1 * eta + k2 * sgn_pow(eta, p, delta) + k3 * sgn(eta, delta)


def _dH(eta: Array, k1, k2, k3, p: float, delta: float, floor: float) -> Array:
    out = k1 + k2 * d_sgn_pow(eta, p, delta, floor)
    # the exact sign's derivative is 0: k3 · 0 adds nothing (k1 > 0, so never to a −0.0)
    return out + k3 * d_sgn(eta, delta) if delta > 0 else out


class PPC:
    """Batched PPC backstepping controller."""

    name = "ppc"

    def __init__(self, cfg: PPCConfig, funnel: Funnel, h: float) -> None:
        self.cfg = cfg
        self.funnel = funnel
        self.h = h
        self.shaper = HeadingShaper(h, cfg.phi_dot, cfg.phi_dot_tau)
        c = cfg
        self.k1 = np.array([c.k1, c.k1, c.k1_theta or c.k1])
        self.k2 = np.array([c.k2, c.k2, c.k2_theta or c.k2])
        self.k3 = np.array([c.k3, c.k3, c.k3_theta])

    def reset(self, q0: Array) -> None:
        self.shaper.reset(q0)
        self.u_prev: Array | None = None

    def planar(
        self,
        t: float,
        e_xy: Array,
        ref: RefSample,
        d_hat: Array,
        d_hat_dot: Array,
        e_dot: Array | None = None,
    ) -> tuple[Array, Array, FunnelState]:
        """Step 1: ``m`` of eq. (30) and its time derivative ``ṁ``."""
        c, F = self.cfg, self.funnel
        fs = F.transform(e_xy, t, slice(0, 2))
        k1, k2, k3 = self.k1[:2], self.k2[:2], self.k3[:2]
        eta, Lam, Phi = fs.eta, fs.Lambda, fs.Phi
        H = _H(eta, k1, k2, k3, c.p, c.delta)
        if c.form == "barrier":
            return self._planar_barrier(t, fs, H, ref, d_hat, d_hat_dot, e_dot)
        m = ref.v + (-Phi - H) / Lam - d_hat[:, :2]
        # analytic derivative along the nominal loop (identities inside the funnel)
        eps, rho = F.eps[:2], fs.rho
        rho_dot, rho_ddot = fs.rho_dot, F.rho_ddot_of(t, slice(0, 2))
        ec = fs.r * eps * rho
        ed = (-Phi - H) / Lam if e_dot is None else e_dot
        # where the exit policy clips, the law sees e_c = ±r_max ε ρ(t): ė_c = e_c ρ̇ / ρ
        ed = np.where(fs.clipped, ec * rho_dot / rho, ed)
        d_ff = rho_ddot * ec / rho + rho_dot * ed / rho - rho_dot**2 * ec / rho**2
        L = 1.0 / Lam
        L_dot = eps * rho_dot - 2 * ec * ed / (eps * rho) + ec**2 * rho_dot / (eps * rho**2)
        eta_dot = Phi + Lam * ed
        H_dot = _dH(eta, k1, k2, k3, c.p, c.delta, c.eta_floor) * eta_dot
        m_dot = ref.a + d_ff - L_dot * H - L * H_dot - d_hat_dot[:, :2]
        return m, m_dot, fs

    def _planar_barrier(
        self,
        t: float,
        fs: FunnelState,
        H: Array,
        ref: RefSample,
        d_hat: Array,
        d_hat_dot: Array,
        e_dot: Array | None,
    ) -> tuple[Array, Array, FunnelState]:
        """Step 1 of the barrier form: ``m = ẋ_d − d̂ + ρ̇ e/ρ − ερ H(η)`` and ``ṁ``."""
        c, F = self.cfg, self.funnel
        k1, k2, k3 = self.k1[:2], self.k2[:2], self.k3[:2]
        eps, rho = F.eps[:2], fs.rho
        rho_dot, rho_ddot = fs.rho_dot, F.rho_ddot_of(t, slice(0, 2))
        er = eps * rho
        ec = fs.r * er  # the error the law sees (clipped to ±r_max ε ρ by the exit policy)
        ff = rho_dot * ec / rho
        m = ref.v + ff - er * H - d_hat[:, :2]
        ed = ff - er * H if e_dot is None else e_dot
        ed = np.where(fs.clipped, ec * rho_dot / rho, ed)  # clipped: r held, η̇ = 0
        d_ff = rho_ddot * ec / rho + rho_dot * ed / rho - rho_dot**2 * ec / rho**2
        eta_dot = fs.Phi + fs.Lambda * ed
        H_dot = _dH(fs.eta, k1, k2, k3, c.p, c.delta, c.eta_floor) * eta_dot
        m_dot = ref.a + d_ff - eps * rho_dot * H - er * H_dot - d_hat_dot[:, :2]
        return m, m_dot, fs

    def __call__(
        self, t: float, q: Array, ref: RefSample, d_hat: Array, d_hat_dot: Array
    ) -> ControlOutput:
        c = self.cfg
        e_xy = q[:, :2] - ref.p
        e_dot = None if self.u_prev is None else model_error_rate(q, self.u_prev, d_hat, ref)
        m, m_dot, _ = self.planar(t, e_xy, ref, d_hat, d_hat_dot, e_dot)
        v, phi, phi_dot = self.shaper(m, m_dot)
        e = np.empty((len(q), 3))
        e[:, :2] = e_xy
        e[:, 2] = wrap_angle(q[:, 2] - phi)
        fs = self.funnel.transform(e[:, 2:], t, slice(2, 3))
        eta3, Lam3, Phi3 = fs.eta[:, 0], fs.Lambda[:, 0], fs.Phi[:, 0]
        H3 = _H(eta3, self.k1[2], self.k2[2], self.k3[2], c.p, c.delta)
        if c.form == "barrier":
            er3 = self.funnel.eps[2] * fs.rho[0]
            ec3 = fs.r[:, 0] * er3
            w = phi_dot - d_hat[:, 2] + fs.rho_dot[0] * ec3 / fs.rho[0] - er3 * H3
        else:
            w = phi_dot - d_hat[:, 2] + (-Phi3 - H3) / Lam3
        u = np.empty((len(q), 2))
        u[:, 0], u[:, 1] = v, w
        self.u_prev = u.copy()
        return ControlOutput(u, e, phi, phi_dot, m)
