"""The environment's observation: what the robot knows at a control tick, as a dict.

Every entry is a float64 :class:`dm_env.specs.Array` of a shape fixed per scenario, and all
of it comes from what the controller of ``atcr-mj run`` sees: the *estimated* pose ``q̂``
(the EKF's with realistic sensing, the truth with perfect sensing), the sensors' readings
and the reference; never the true pose.

* ``time`` (1,): ``t_k = k h`` (s);
* ``pose`` (3,): the estimate ``q̂ = [x̂, ŷ, θ̂]`` (world frame, θ̂ continuous);
* ``error`` (3,): the tracking error in the body frame, ``R(−θ̂)(p̂ − p_d)`` (along,
  across), and ``wrap(θ̂ − θ_d)`` with ``θ_d`` the path tangent;
* ``funnel`` (3,): the funnel bound ``ε_i ρ_i(t)`` (m, m, rad);
* ``ref_position``, ``ref_velocity``, ``ref_acceleration`` (2,) each: ``p_d``, ``ṗ_d``,
  ``p̈_d`` at ``t`` (world frame);
* ``ref_preview`` (P, 2): ``R(−θ̂)(p_d(t + jΔ) − p̂)`` for ``j = 1 … P``, the path ahead in
  the body frame (``preview`` = P points, ``preview_dt`` = Δ);
* ``velocity`` (2,): the measured ``[v, ω]``, the encoders' speed and the gyro's rate
  (perfect sensing: the true body speed and yaw rate);
* ``d_hat``, ``d_hat_dot`` (3,) each: the observer's estimate ``d̂`` and its rate, present
  only with an observer (``observer`` ≠ ``none``).

``θ_d = atan2(ẏ_d, ẋ_d)``; where the reference is at rest the heading of the nearest moving
tick is held (the last one, or at the start the first one). The world-frame reference
entries are what a controller of the harness needs to act exactly as in ``atcr-mj run``
(:class:`~atcr_mj.env.policy.PaperPolicy`).
"""

from __future__ import annotations

from collections import OrderedDict

import numpy as np
from dm_env import specs

from ..control.kinematics import wrap_angle
from ..control.reference import Reference
from ..engines.base import Tick

Array = np.ndarray


def path_heading(v: Array) -> Array:
    """The tangent heading of reference velocities ``v`` (K, 2), continuous, with the nearest
    moving tick's heading held where ``|v| ≤ 1e-9`` (zero if the reference never moves)."""
    moving = np.hypot(v[:, 0], v[:, 1]) > 1e-9
    if not moving.any():
        return np.zeros(len(v))
    idx = np.maximum.accumulate(np.where(moving, np.arange(len(v)), -1))
    idx[idx < 0] = int(np.argmax(moving))
    return np.unwrap(np.arctan2(v[idx, 1], v[idx, 0]))


class ObservationModel:
    """The observation spec and the observation of a tick (the module docstring)."""

    def __init__(self, reference: Reference, times: Array, ref_v: Array, bound: Array,
                 preview: int, preview_dt: float, with_observer: bool) -> None:
        self.heading = path_heading(ref_v)  # θ_d per tick
        self.bound = bound
        self.with_observer = with_observer
        self.preview = np.zeros((len(times), preview, 2))
        if preview:
            ahead = times[:, None] + preview_dt * np.arange(1, preview + 1)[None, :]
            self.preview = reference.sample(ahead.ravel()).p.reshape(len(times), preview, 2)
        shapes = {"time": (1,), "pose": (3,), "error": (3,), "funnel": (3,),
                  "ref_position": (2,), "ref_velocity": (2,), "ref_acceleration": (2,),
                  "ref_preview": (preview, 2), "velocity": (2,)}
        if with_observer:
            shapes.update(d_hat=(3,), d_hat_dot=(3,))
        self.spec = OrderedDict((k, specs.Array(s, np.float64, name=k))
                                for k, s in shapes.items())

    def error(self, tick: Tick) -> Array:
        """World-frame error of the estimate against ``p_d`` and ``θ_d``: ``(1, 3)``."""
        e = np.empty((1, 3))
        e[:, :2] = tick.q[:, :2] - tick.ref.p
        e[:, 2] = wrap_angle(tick.q[:, 2] - self.heading[tick.k])
        return e

    def __call__(self, tick: Tick, velocity: Array) -> OrderedDict[str, Array]:
        """The observation of ``tick`` (one simulation) with the measured ``velocity``."""
        q, k = tick.q[0], tick.k
        c, s = np.cos(q[2]), np.sin(q[2])
        to_body = np.array([[c, s], [-s, c]])
        e = self.error(tick)[0]
        obs = OrderedDict(
            time=np.array([tick.t], dtype=np.float64),
            pose=q.astype(np.float64, copy=True),
            error=np.concatenate([to_body @ e[:2], e[2:]]),
            funnel=np.array(self.bound[k], dtype=np.float64),
            ref_position=tick.ref.p[0].copy(),
            ref_velocity=tick.ref.v[0].copy(),
            ref_acceleration=tick.ref.a[0].copy(),
            ref_preview=(self.preview[k] - q[:2]) @ to_body.T,
            velocity=np.asarray(velocity, dtype=np.float64),
        )
        if self.with_observer:
            obs["d_hat"] = tick.d_hat[0].copy()
            obs["d_hat_dot"] = tick.d_hat_dot[0].copy()
        return obs
