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

    def advance(self, h: float) -> None:
        steps = int(round(h / self.dt))
        dt = h / steps
        q, t = self.q, self.t
        v, w = self.u[:, 0], self.u[:, 1]
        d = self.dist.at(t + 0.5 * dt * np.arange(2 * steps + 1))  # all RK4 stage times

        vw = np.stack([v, v, w], axis=1)

        def f(q: Array, d: Array) -> Array:
            # kinematics.unicycle_rhs(q, u, d), with [v, v, ω] formed once per period
            # instead of at each of the 4·steps stages (the paper's plant at 1 kHz is the
            # hot loop of the kinematic study)
            th = q[:, 2:3]
            return vw * np.concatenate([np.cos(th), np.sin(th), np.ones_like(th)], axis=1) + d

        for j in range(steps):
            k1 = f(q, d[2 * j])
            k2 = f(q + 0.5 * dt * k1, d[2 * j + 1])
            k3 = f(q + 0.5 * dt * k2, d[2 * j + 1])
            k4 = f(q + dt * k3, d[2 * j + 2])
            q = q + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        self.q, self.t = q, t + h

    def d_true(self, t: float) -> Array:
        """The injected ``d_v(t)`` itself (exogenous: it does not depend on the input)."""
        return self.dist(t)

    def extras(self) -> dict[str, Array]:
        return {}

    def fault(self) -> list[str | None]:
        ok = np.all(np.isfinite(self.q), axis=1)
        return [None if f else "non-finite state" for f in ok]
