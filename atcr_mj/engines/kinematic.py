"""The paper's plant: the unicycle eq. (1) with an injected disturbance, integrated by RK4.

The control input is held (zero-order hold) over each control period ``h``, which is split
into ``h / plant_dt`` RK4 steps; the time-varying disturbance ``d_v(t)`` is evaluated at the
RK4 stages. Optional input saturation (``limits.v_max``, ``limits.w_max``) clips ``v`` and
``ω`` independently; the observer is told the clipped input.
"""

from __future__ import annotations

import functools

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
        """``h / plant_dt`` RK4 steps of ``q̇ = [v cos θ, v sin θ, ω] + d_v(t)``, ``u`` held.

        The right-hand side's θ row, ``ω + d_θ``, does not depend on the state, so the θ of
        every stage of every step follows from the stage disturbances alone (each step adds
        ``dt/6 (k₁ + 2k₂ + 2k₃ + k₄)``, summed in order by ``np.add.accumulate``); the
        ``cos``/``sin`` of all the stages are then one call each, and the x, y steps are
        accumulated the same way. Each entry is the same float expression, evaluated in the
        same order, as stepping stage by stage (``ω · 1 = ω`` exactly), so the result is bit
        for bit that of the per-stage loop — in a fixed number of numpy calls per period.
        """
        steps = int(round(h / self.dt))
        dt = h / steps
        q = self.q
        ds = self._stage_disturbance(h, steps)[_stage_rows(steps)]  # (4, S, N, 3)
        v, w = self.u[:, 0], self.u[:, 1]
        half, sixth = 0.5 * dt, dt / 6.0
        kth = w + ds[..., 2]  # θ rates of the four stages (stages 2 and 3 share d)
        th = np.empty((steps + 1, len(q)))  # θ at the start of each step, then the end
        th[0] = q[:, 2]
        th[1:] = sixth * (kth[0] + 2 * kth[1] + 2 * kth[2] + kth[3])
        th = np.add.accumulate(th, axis=0)
        base = th[:-1]
        stage_th = np.empty_like(kth)  # θ at which each stage evaluates the right-hand side
        stage_th[0] = base
        stage_th[1:] = base + _stage_steps(half, dt) * kth[:3]
        k = np.empty(kth.shape + (2,))
        k[..., 0] = v * np.cos(stage_th) + ds[..., 0]
        k[..., 1] = v * np.sin(stage_th) + ds[..., 1]
        xy = np.empty((steps + 1, len(q), 2))
        xy[0] = q[:, :2]
        xy[1:] = sixth * (k[0] + 2 * k[1] + 2 * k[2] + k[3])
        out = np.empty_like(q)
        out[:, :2] = np.add.accumulate(xy, axis=0)[-1]
        out[:, 2] = th[-1]
        self.q, self.t = out, self.t + h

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
        ok = np.isfinite(self.q).all(axis=1)
        return [None if f else "non-finite state" for f in ok]


@functools.lru_cache(maxsize=8)
def _stage_rows(steps: int) -> Array:
    """Rows of the ``2·steps + 1`` stage disturbances each RK4 stage of each step uses,
    ``(4, steps)``: ``2j``, ``2j + 1`` (twice, the midpoint) and ``2j + 2`` (read-only)."""
    j2 = 2 * np.arange(steps)
    out = np.stack([j2, j2 + 1, j2 + 1, j2 + 2])
    out.flags.writeable = False
    return out


@functools.lru_cache(maxsize=8)
def _stage_steps(half: float, dt: float) -> Array:
    """The offsets of RK4 stages 2–4 from the step's θ per unit rate, ``½dt, ½dt, dt``,
    shaped ``(3, 1, 1)`` (read-only)."""
    out = np.array([half, half, dt])[:, None, None]
    out.flags.writeable = False
    return out
