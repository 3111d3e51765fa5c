"""The paper's plant: the unicycle eq. (1) with an injected disturbance, integrated by RK4.

The control input is held (zero-order hold) over each control period ``h``, which is split
into ``h / plant_dt`` RK4 steps; the time-varying disturbance ``d_v(t)`` is evaluated at the
RK4 stages. Optional input saturation (``limits.v_max``, ``limits.w_max``) clips ``v`` and
``ω`` independently; the observer is told the clipped input.
"""

from __future__ import annotations

import numpy as np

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
        self.t = 0.0

    def reset(self, q0: Array) -> None:
        self._blk: tuple[tuple[float, int], dict[float, int], Array] | None = None
        self.q = q0.astype(float).copy()
        self.u = np.zeros((self.n, 2))
        self.t = 0.0

    def truth(self) -> dict[str, Array]:
        return {"q": self.q.copy()}

    def apply(self, u_cmd: Array, t: float) -> Array:
        u = u_cmd.copy()
        u[:, 0] = np.clip(u[:, 0], -self.v_max, self.v_max)
        u[:, 1] = np.clip(u[:, 1], -self.w_max, self.w_max)
        self.u = u
        return u.copy()

    BLOCK = 4096  # stage rows × runs of the RK4 stage disturbances evaluated at once

    def advance(self, h: float) -> None:
        steps = int(round(h / self.dt))
        dt = h / steps
        q, d = self.q, self._stage_disturbance(h, steps)
        v, w = self.u[:, 0], self.u[:, 1]
        # kinematics.unicycle_rhs(q, u, d) = [v, v, ω] * [cos θ, sin θ, 1] + d, with
        # [v, v, ω] formed once per period and only θ carried through the RK4 stages (the
        # right-hand side depends on θ alone); each entry is the same float expression as
        # the (N, 3) form, so the result is bit-identical to it
        vw = np.empty_like(q)
        vw[:, 0], vw[:, 1], vw[:, 2] = v, v, w
        cs = np.ones_like(q)
        c, s = cs[:, 0], cs[:, 1]
        half, sixth = 0.5 * dt, dt / 6.0

        def f(th: Array, dj: Array) -> Array:
            np.cos(th, out=c)
            np.sin(th, out=s)
            return vw * cs + dj

        for j in range(steps):
            th = q[:, 2]
            k1 = f(th, d[2 * j])
            k2 = f(th + half * k1[:, 2], d[2 * j + 1])
            k3 = f(th + half * k2[:, 2], d[2 * j + 1])
            k4 = f(th + dt * k3[:, 2], d[2 * j + 2])
            q = q + sixth * (k1 + 2 * k2 + 2 * k3 + k4)
        self.q, self.t = q, self.t + h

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

    def d_true(self, t: float) -> Array:
        """The injected ``d_v(t)`` itself (exogenous: it does not depend on the input)."""
        i = getattr(self, "_d_at", {}).get(t)
        return self.dist(t) if i is None else self._d_vals[i].copy()

    def extras(self) -> dict[str, Array]:
        return {}

    def fault(self) -> list[str | None]:
        ok = np.all(np.isfinite(self.q), axis=1)
        return [None if f else "non-finite state" for f in ok]
