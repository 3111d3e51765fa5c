"""The paper's plant: the unicycle eq. (1) with an injected disturbance, integrated by RK4.

The control input is held (zero-order hold) over each control period ``h``, which is split
into ``h / plant_dt`` RK4 steps; the time-varying disturbance ``d_v(t)`` is evaluated at the
RK4 stages. Optional input saturation (``limits.v_max``, ``limits.w_max``) clips ``v`` and
``ω`` independently; the observer is told the clipped input.
"""

from __future__ import annotations

import numpy as np

from ..control.compiled import all_finite, clip_rows, kernel
from ..control.disturbance import Disturbance

Array = np.ndarray


class KinematicPlant:
    def __init__(
        self,
        disturbance: Disturbance,
        plant_dt: float,
        v_max: float = np.inf,
        w_max: float = np.inf,
    ) -> None:
        self.dist = disturbance
        self.n = disturbance.n
        self.dt = plant_dt
        self.v_max, self.w_max = v_max, w_max
        self._hi = np.array([v_max, w_max], dtype=float)  # the saturation of apply()
        self._lo = -self._hi
        self.t = 0.0

    def reset(self, q0: Array) -> None:
        self._blk: tuple[tuple[float, int], dict[float, int], Array] | None = None
        self.q = q0.astype(float).copy()
        self.u = np.zeros((self.n, 2))
        self.t = 0.0

    def truth(self) -> dict[str, Array]:
        return {"q": self.q.copy()}

    def apply(self, u_cmd: Array, t: float) -> Array:
        """``v`` and ``ω`` clipped to ``±v_max``, ``±w_max`` (``np.clip``'s floats, in one
        kernel call instead of its wrapper's per column)."""
        u = clip_rows(np.asarray(u_cmd, dtype=float), self._lo, self._hi)
        self.u = u
        return u.copy()

    BLOCK = 4096  # stage rows × runs of the RK4 stage disturbances evaluated at once

    def advance(self, h: float) -> None:
        """``h / plant_dt`` RK4 steps of ``q̇ = [v cos θ, v sin θ, ω] + d_v(t)``, ``u`` held,
        by :func:`_rk4` with the ``2·steps + 1`` stage disturbances of the period."""
        steps = int(round(h / self.dt))
        self.q = _rk4(self.q, self.u, self._stage_disturbance(h, steps), steps, h / steps)
        self.t = self.t + h

    def _stage_disturbance(self, h: float, steps: int) -> Array:
        """``d_v`` at the ``2·steps + 1`` RK4 stage times of the period from ``self.t``,
        ``(2·steps + 1, N, 3)``: evaluated for ``BLOCK / N`` periods at once (the times of
        later periods accumulate ``t + h`` exactly as :meth:`advance` does; ``d_v`` is
        element-wise in time, so the values are those of one period at a time)."""
        key = (h, steps)
        blk = self._blk
        if blk is None or blk[0] != key or self.t not in blk[1]:
            dt = h / steps
            starts, t = [], self.t
            for _ in range(max(8, self.BLOCK // self.n)):
                starts.append(t)
                t = t + h
            offs = 0.5 * dt * np.arange(2 * steps + 1)
            ts = np.asarray(starts)[:, None] + offs[None, :]
            vals = self.dist.at(ts.ravel()).reshape(ts.shape + (self.n, 3))
            blk = self._blk = (key, {t0: i for i, t0 in enumerate(starts)}, vals)
        return blk[2][blk[1][self.t]]

    def expect_d_true(self, ts: Array) -> None:
        """Evaluate ``d_v`` at the times ``ts`` the loop will ask :meth:`d_true` for, at once
        (it depends on ``t`` only); other times are still evaluated on demand."""
        ts = np.asarray(ts, dtype=float).ravel()
        self._d_at = {float(t): i for i, t in enumerate(ts)}
        self._d_vals = self.dist.at(ts)
        self._d_vals.flags.writeable = False  # d_true hands out its rows, read-only

    def d_true(self, t: float) -> Array:
        """The injected ``d_v(t)`` itself (exogenous: it does not depend on the input); at a
        time :meth:`expect_d_true` evaluated, a read-only row of its table."""
        i = getattr(self, "_d_at", {}).get(t)
        return self.dist(t) if i is None else self._d_vals[i]

    def extras(self) -> dict[str, Array]:
        return {}

    def fault(self) -> list[str | None]:
        if all_finite(self.q):  # the common case: no per-run list to build
            return [None] * self.n
        ok = np.isfinite(self.q).all(axis=1)
        return [None if f else "non-finite state" for f in ok]


@kernel
def _rk4(q: Array, u: Array, ds: Array, steps: int, dt: float) -> Array:
    """``steps`` RK4 steps of each run from ``q`` (N, 3) under ``u`` (N, 2); stage ``j`` of a
    step at ``t_k + (j/2) dt`` uses ``ds[2k + j]`` (the midpoint's two stages share one)."""
    half, sixth = 0.5 * dt, dt / 6.0
    out = np.empty_like(q)
    for i in range(q.shape[0]):
        x, y, th = q[i, 0], q[i, 1], q[i, 2]
        v, w = u[i, 0], u[i, 1]
        for k in range(steps):
            d1, d2, d3 = ds[2 * k, i], ds[2 * k + 1, i], ds[2 * k + 2, i]
            # θ's rate ω + d_θ does not depend on the state: the stages' θ first
            k1t, k2t, k4t = w + d1[2], w + d2[2], w + d3[2]
            th2, th4 = th + half * k1t, th + dt * k2t
            th3 = th + half * k2t
            k1x, k1y = v * np.cos(th) + d1[0], v * np.sin(th) + d1[1]
            k2x, k2y = v * np.cos(th2) + d2[0], v * np.sin(th2) + d2[1]
            k3x, k3y = v * np.cos(th3) + d2[0], v * np.sin(th3) + d2[1]
            k4x, k4y = v * np.cos(th4) + d3[0], v * np.sin(th4) + d3[1]
            x = x + sixth * (k1x + 2 * k2x + 2 * k3x + k4x)
            y = y + sixth * (k1y + 2 * k2y + 2 * k3y + k4y)
            th = th + sixth * (k1t + 2 * k2t + 2 * k2t + k4t)
        out[i, 0], out[i, 1], out[i, 2] = x, y, th
    return out
