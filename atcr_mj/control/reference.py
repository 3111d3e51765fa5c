"""Reference trajectories ``p_d(t)`` with velocity ``ṗ_d`` and acceleration ``p̈_d``.

Each reference is a small object with ``sample(t) -> RefSample`` (the :class:`Reference`
protocol, beside ``Plant``, ``Observer`` and ``Controller``) where ``t`` is a scalar or
an ``(N,)`` array; positions, velocities and accelerations come back with shape ``(N, 2)``.
Only ``(x_d, y_d)`` is a command (the paper, Sec. III-B: ``θ_d`` follows from the path),
``heading`` is the tangent direction ``atan2(ẏ_d, ẋ_d)`` given for plots and initial poses.

* :class:`Circle` — the paper's ``x_r = cos t``, ``y_r = sin t`` for ``radius=1, speed=1``.
* :class:`Lemniscate` — a figure-eight of Gerono, ``x = a sin(Ωt)``, ``y = (a/2) sin(2Ωt)``.
* :class:`WaypointPath` — a C² natural cubic spline through waypoints, re-parametrised by
  arc length and driven along it by a trapezoidal speed profile (accelerate at ``accel`` to
  ``speed``, cruise, decelerate to rest at the last point), optionally slowed in curves so
  that the lateral acceleration ``v² κ`` stays below ``lat_accel``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple, Protocol

import numpy as np
from scipy.interpolate import CubicSpline

Array = np.ndarray


class RefSample(NamedTuple):
    """Reference at one instant (batched): position, velocity, acceleration, each (N, 2).
    Immutable; a named tuple rather than a frozen dataclass because the loop builds one a
    tick (0.3 µs against 1 µs)."""

    p: Array
    v: Array
    a: Array

    @property
    def heading(self) -> Array:
        """Path tangent ``atan2(ẏ_d, ẋ_d)``, shape (N,)."""
        return np.arctan2(self.v[:, 1], self.v[:, 0])


class Reference(Protocol):
    """What the closed loop needs of a reference: ``sample(t)`` for a scalar or ``(K,)`` t."""

    def sample(self, t: Array | float) -> RefSample: ...


def _as_t(t: Array | float) -> Array:
    return np.atleast_1d(np.asarray(t, dtype=float))


@dataclass(frozen=True)
class Circle:
    """``p_d = c + R [cos(Ωt + φ0), sin(Ωt + φ0)]`` with ``Ω = speed / R``."""

    radius: float = 1.0
    speed: float = 1.0
    center: tuple[float, float] = (0.0, 0.0)
    phase: float = 0.0

    def sample(self, t: Array | float) -> RefSample:
        t = _as_t(t)
        om = self.speed / self.radius
        a = om * t + self.phase
        c, s = np.cos(a), np.sin(a)
        R = self.radius
        p = np.stack([self.center[0] + R * c, self.center[1] + R * s], -1)
        v = np.stack([-R * om * s, R * om * c], -1)
        acc = np.stack([-R * om**2 * c, -R * om**2 * s], -1)
        return RefSample(p, v, acc)


@dataclass(frozen=True)
class Lemniscate:
    """Figure-eight of Gerono: ``x = c_x + a sin(Ωt + φ0)``, ``y = c_y + (a/2) sin 2(Ωt + φ0)``.

    ``Ω = speed / a`` so the speed at the crossing point is about ``speed·√2``.
    """

    size: float = 2.0
    speed: float = 0.5
    center: tuple[float, float] = (0.0, 0.0)
    phase: float = 0.0

    def sample(self, t: Array | float) -> RefSample:
        t = _as_t(t)
        A = self.size
        om = self.speed / A
        g = om * t + self.phase
        p = np.stack([self.center[0] + A * np.sin(g), self.center[1] + 0.5 * A * np.sin(2 * g)], -1)
        v = np.stack([A * om * np.cos(g), A * om * np.cos(2 * g)], -1)
        acc = np.stack([-A * om**2 * np.sin(g), -2 * A * om**2 * np.sin(2 * g)], -1)
        return RefSample(p, v, acc)


class Ramped:
    """Start a periodic reference from rest: ``p_d(t) = p(τ(t))`` with a smooth time warp.

    ``τ(t) = t³/T² − t⁴/(2T³)`` for ``t < T`` and ``t − T/2`` after, so ``τ̇`` rises from 0 to 1
    over ``T`` seconds (``τ̇ = 3s² − 2s³``, ``s = t/T``) and ``τ``, ``τ̇``, ``τ̈`` are continuous.
    Then ``ṗ_d = p'(τ) τ̇`` and ``p̈_d = p''(τ) τ̇² + p'(τ) τ̈``. A robot that starts at rest
    cannot follow a reference that starts at speed; the paper's circle (``T = 0``) does.
    """

    def __init__(self, ref, ramp: float) -> None:
        self.ref, self.T = ref, float(ramp)

    def sample(self, t: Array | float) -> RefSample:
        t = _as_t(t)
        T = self.T
        s = np.clip(t / T, 0.0, 1.0)
        tau = np.where(t < T, T * (s**3 - 0.5 * s**4), t - 0.5 * T)
        tau_d = np.where(t < T, 3 * s**2 - 2 * s**3, 1.0)
        tau_dd = np.where(t < T, (6 * s - 6 * s**2) / T, 0.0)
        base = self.ref.sample(tau)
        return RefSample(base.p, base.v * tau_d[:, None],
                         base.a * tau_d[:, None] ** 2 + base.v * tau_dd[:, None])


class WaypointPath:
    """Smooth path through waypoints, time-parametrised by a speed profile.

    The geometry is a natural cubic spline in the chord-length parameter; it is sampled
    densely to build the arc-length table ``s(u)``. The time law ``s(t)`` is a trapezoid
    (``accel``, ``speed``) computed on the arc length, with the cruise speed limited to
    ``√(lat_accel / κ(s))`` in curves when ``lat_accel > 0``; between table points (5 mm)
    the acceleration is constant, so ``s(t)`` is exactly piecewise quadratic. ``sample(t)`` returns
    ``p(s(t))``, ``p' ṡ`` and ``p'' ṡ² + p' s̈`` (derivatives with respect to arc length).
    The robot is at rest at both ends.
    """

    def __init__(
        self,
        points: list[list[float]] | Array,
        speed: float = 0.5,
        accel: float = 0.5,
        lat_accel: float = 0.0,
    ) -> None:
        pts = np.asarray(points, dtype=float)
        if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) < 2:
            raise ValueError("waypoints must be a list of at least two [x, y] points")
        if speed <= 0 or accel <= 0:
            raise ValueError("waypoint speed and accel must be > 0")
        self.points = pts
        u = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
        if np.any(np.diff(u) <= 0):
            raise ValueError("consecutive waypoints must differ")
        self._spline = CubicSpline(u, pts, bc_type="natural", axis=0)
        # dense arc-length table
        ud = np.linspace(0.0, u[-1], max(200, int(u[-1] / 0.005)))
        p, p_u, p_uu = self._eval(ud)
        speed_u = np.linalg.norm(p_u, axis=1)
        s = np.concatenate([[0.0], np.cumsum(0.5 * (speed_u[1:] + speed_u[:-1]) * np.diff(ud))])
        self._ud, self._s = ud, s
        self.length = float(s[-1])
        kappa = np.abs(p_u[:, 0] * p_uu[:, 1] - p_u[:, 1] * p_uu[:, 0]) / speed_u**3
        vmax = np.full_like(s, speed)
        if lat_accel > 0:
            vmax = np.minimum(vmax, np.sqrt(lat_accel / np.maximum(kappa, 1e-9)))
        # forward/backward passes of v² ≤ v_prev² + 2 a Δs: the trapezoid with curve limits
        ds = np.diff(s)
        v2 = vmax**2
        v2[0] = 0.0
        for k in range(1, len(s)):
            v2[k] = min(v2[k], v2[k - 1] + 2 * accel * ds[k - 1])
        v2[-1] = 0.0
        for k in range(len(s) - 2, -1, -1):
            v2[k] = min(v2[k], v2[k + 1] + 2 * accel * ds[k])
        vs = np.sqrt(np.maximum(v2, 0.0))
        # time along s: dt = ds / v_mean (v_mean > 0 except at the very ends)
        vm = 0.5 * (vs[1:] + vs[:-1])
        t = np.concatenate([[0.0], np.cumsum(ds / np.maximum(vm, 1e-6))])
        # time law: v² is linear in s on each table interval, i.e. constant acceleration
        # a_k = (v_{k+1}² − v_k²) / (2 Δs_k), so s(t) is exactly quadratic per interval
        self.duration = float(t[-1])
        self._t_tab, self._v_tab = t, vs
        self._a_tab = np.diff(vs**2) / (2 * ds)

    def _eval(self, uq: Array) -> tuple[Array, Array, Array]:
        """Spline value and first two derivatives in the chord parameter."""
        sp = self._spline
        return sp(uq), sp(uq, 1), sp(uq, 2)

    def sample(self, t: Array | float) -> RefSample:
        t = np.clip(_as_t(t), 0.0, self.duration)
        k = np.clip(np.searchsorted(self._t_tab, t, side="right") - 1, 0, len(self._a_tab) - 1)
        tau = t - self._t_tab[k]
        sdd = self._a_tab[k]
        sd = self._v_tab[k] + sdd * tau
        s = np.minimum(self._s[k] + self._v_tab[k] * tau + 0.5 * sdd * tau**2, self.length)
        if np.any(t >= self.duration):
            sd, sdd = np.where(t >= self.duration, 0.0, sd), np.where(t >= self.duration, 0, sdd)
        uq = np.interp(s, self._s, self._ud)
        p, p_u, p_uu = self._eval(uq)
        n2 = np.sum(p_u**2, axis=1, keepdims=True)
        p_s = p_u / np.sqrt(n2)
        p_ss = (p_uu - np.sum(p_u * p_uu, axis=1, keepdims=True) / n2 * p_u) / n2
        return RefSample(p, p_s * sd[:, None], p_ss * sd[:, None] ** 2 + p_s * sdd[:, None])
