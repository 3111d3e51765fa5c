"""``--engine mujoco``: one MuJoCo simulation of the skid-steer ATCR (and its trolleys).

Per control tick of period ``h`` (a whole multiple of the model's 2 ms step):

* **measure** — ``q = [x, y, θ]`` from the sensors (``base_pos``, yaw of ``base_quat``,
  unwrapped so θ is continuous), with optional seeded Gaussian noise and a latency of
  ``sensors.latency`` control ticks;
* **apply** — the :class:`~atcr_mj.control.mapper.WheelMapper` turns ``(v, ω)`` into four
  wheel-speed servo commands (curvature-keeping limits); the limited ``(v, ω)`` is returned
  as the applied input, which the observer uses (anti-windup);
* **advance** — the floor friction schedule is applied, then ``mj_step`` runs ``h / dt``
  times with the wheel commands held (zero-order hold).

Recorded per tick: the ground-truth lumped disturbance
``d_true = q̇_measured − T(θ) u_applied`` with ``q̇ = [v_x, v_y]`` of the world-frame velocity
sensor and the gyro's yaw rate (``u_applied`` equals the controller's command unless the
mapper limited it), the per-wheel longitudinal slip ratio
``(r ω_w − v_w) / max(|r ω_w|, |v_w|, 0.05 m/s)`` with ``v_w = v_x^body − ω_z y_w`` the
contact-point speed, the body side-slip velocity ``v_y^body``, the yaw-rate ratio (measured
/ applied ω), wheel speeds, commands, actuator torques, saturation and the full ``qpos``
(for the video).

Faults stop the run (``status: diverged``): a non-finite state, a MuJoCo warning (bad qacc,
contact or constraint buffer full, …), the base tilted more than 60° or lifted off the floor.
"""

from __future__ import annotations

from collections import deque

import mujoco
import numpy as np

from ..control.kinematics import unwrap_towards
from ..control.mapper import WheelMapper, chi_of_mu, load_calibration
from ..errors import ConfigError

Array = np.ndarray

WARNINGS = {
    mujoco.mjtWarning.mjWARN_BADQACC: "bad qacc (unstable simulation)",
    mujoco.mjtWarning.mjWARN_BADQVEL: "bad qvel",
    mujoco.mjtWarning.mjWARN_BADQPOS: "bad qpos",
    mujoco.mjtWarning.mjWARN_CONTACTFULL: "contact buffer full",
    mujoco.mjtWarning.mjWARN_CNSTRFULL: "constraint buffer full",
}


def yaw_of_quat(q: Array) -> float:
    w, x, y, z = q
    return float(np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z)))


class PhysicsPlant:
    """A :class:`~atcr_mj.engines.base.Plant` backed by one ``MjData``."""

    n = 1

    def __init__(self, cfg) -> None:
        self.cfg = cfg
        self.rng = np.random.default_rng(cfg.seed)

    # ------------------------------------------------------------------ set-up
    def reset(self, q0: Array) -> None:
        from ..world.scene import build_scene

        cfg = self.cfg
        try:
            self.scene = build_scene(cfg.robot, cfg.trolley, cfg.floor, cfg.trolleys,
                                     tuple(q0[0]))
        except ValueError as exc:
            raise ConfigError("trolleys" if "trolley" in str(exc) else "floor", str(exc)) from None
        m = self.model = self.scene.model
        info = self.info = self.scene.info
        dt = m.opt.timestep
        ratio = cfg.h / dt
        if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
            raise ConfigError("control_dt", f"must be a whole multiple of the physics step "
                              f"{dt} s, got {cfg.h}")
        self.substeps = int(round(ratio))
        self.data = self.scene.make_data()
        mc = cfg.mapper
        chi = mc.track_factor if mc.track_factor > 0 else chi_of_mu(cfg.floor.mu,
                                                                    load_calibration())
        speed_max = mc.wheel_speed_max or cfg.robot.wheel_speed_limit
        self.mapper = WheelMapper(info.wheel_radius, info.track, chi, speed_max,
                                  mc.wheel_accel_max, cfg.h)
        self.mapper.reset(1)
        self.chi = float(np.asarray(chi))
        self.act = np.asarray(info.wheel_actuator_ids)
        self.wdof = np.asarray(info.wheel_dof_adrs)
        self.y_w = np.array([1, -1, 1, -1]) * info.half_track  # fl, fr, rl, rr
        self.torque_limit = cfg.robot.wheel_torque_limit
        self._theta = float(q0[0, 2])
        self._queue: deque = deque(maxlen=cfg.sensors.latency + 1)
        self.u_app = np.zeros((1, 2))
        self.wheel_cmd = np.zeros(4)
        self.limited = False
        self._warn0 = self.data.warning.number.copy()
        self._read()

    # ------------------------------------------------------------------ sensing
    def _read(self) -> None:
        """Ground truth from the sensors (no noise): pose, velocities, wheel states."""
        d, info = self.data, self.info
        pos = info.sensor(d, "base_pos")
        self._theta = unwrap_towards(yaw_of_quat(info.sensor(d, "base_quat")), self._theta)
        self.q_true = np.array([[pos[0], pos[1], self._theta]])
        vel = info.sensor(d, "base_linvel")
        self.yaw_rate = float(info.sensor(d, "base_gyro")[2])
        self.q_dot = np.array([[vel[0], vel[1], self.yaw_rate]])
        c, s = np.cos(self._theta), np.sin(self._theta)
        self.v_body = np.array([c * vel[0] + s * vel[1], -s * vel[0] + c * vel[1]])
        self.wheel_speed = d.qvel[self.wdof].copy()
        self.torque = d.actuator_force[self.act].copy()
        meas = self.q_true.copy()
        sc = self.cfg.sensors
        if sc.noise_pos > 0:
            meas[0, :2] += self.rng.normal(0.0, sc.noise_pos, 2)
        if sc.noise_yaw > 0:
            meas[0, 2] += self.rng.normal(0.0, sc.noise_yaw)
        self._queue.append(meas)

    def measure(self) -> Array:
        return self._queue[0].copy()

    # ------------------------------------------------------------------ actuation
    def apply(self, u_cmd: Array, t: float) -> Array:
        wheel, u_app, limited, _ = self.mapper(u_cmd)
        self.wheel_cmd = wheel[0]
        self.data.ctrl[self.act] = self.wheel_cmd
        self.u_app = u_app
        self.limited = bool(limited[0])
        return u_app.copy()

    def advance(self, h: float) -> None:
        from ..world.floor import apply_floor_friction

        apply_floor_friction(self.model, self.info, float(self.data.time), self.cfg.floor)
        mujoco.mj_step(self.model, self.data, nstep=self.substeps)
        self._read()

    # ------------------------------------------------------------------ records
    def d_true(self, t: float) -> Array:
        th = self.q_true[0, 2]
        v, w = self.u_app[0]
        return self.q_dot - np.array([[v * np.cos(th), v * np.sin(th), w]])

    def extras(self) -> dict[str, Array]:
        r = self.info.wheel_radius
        rw = r * self.wheel_speed
        v_w = self.v_body[0] - self.yaw_rate * self.y_w
        slip = (rw - v_w) / np.maximum(np.maximum(np.abs(rw), np.abs(v_w)), 0.05)
        w_app = self.u_app[0, 1]
        ratio = self.yaw_rate / w_app if abs(w_app) > 0.1 else np.nan
        sat = self.limited or bool(np.any(np.abs(self.torque) >= 0.99 * self.torque_limit))
        out = {
            "wheel_speed": self.wheel_speed, "wheel_cmd": self.wheel_cmd, "slip_long": slip,
            "lateral_vel": self.v_body[1], "yaw_rate_ratio": ratio, "torque": self.torque,
            "saturated": float(sat), "q_true": self.q_true[0], "qpos": self.data.qpos.copy(),
        }
        if self.info.n_trolleys:
            out["trolley_xy"] = self.data.xpos[np.asarray(self.info.trolley_body_ids), :2]
        return {k: np.asarray(v, dtype=float)[None] for k, v in out.items()}  # batch axis

    def fault(self) -> str | None:
        d = self.data
        if not (np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.qvel))):
            return "non-finite state"
        grew = d.warning.number - self._warn0
        for w, text in WARNINGS.items():
            if grew[int(w)] > 0:
                return f"MuJoCo warning: {text}"
        zz = d.xmat[self.info.base_body_id].reshape(3, 3)[2, 2]
        if zz < 0.5:
            return f"robot flipped (base tilt {np.degrees(np.arccos(np.clip(zz, -1, 1))):.0f} deg)"
        if d.xpos[self.info.base_body_id, 2] > 0.5:
            return "robot left the floor"
        return None
