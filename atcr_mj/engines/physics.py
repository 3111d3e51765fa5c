"""Physics engines: ``mujoco`` (one MjData per simulation) and ``batch`` (``mujoco.batch``).

One plant, :class:`PhysicsPlant`, advances ``N`` simulations that share a compiled model
structure (same number of trolleys and floor tiles); each simulation has its own world and
drive parameters (:class:`~atcr_mj.engines.params.SimParams`: friction, masses, …), compiled
into its own ``MjModel``. Two steppers (:mod:`atcr_mj.engines.steppers`) move them and expose
the same ``(N, …)`` arrays, so every line of sensing, mapping and recording below is shared.

Per control tick of period ``h`` (a whole multiple of the model's 2 ms step):

* **truth** — the true pose ``q = [x, y, θ]`` from the base's free joint (``qpos``: the state
  at the tick itself; θ unwrapped so it is continuous), its body yaw rate (``qvel``) and the
  wheel angles (the robot spec's wheels, the ATCR's four). The sensing model
  (:mod:`atcr_mj.sensing`) turns these into the estimate the controller sees;
* **apply** — the :class:`~atcr_mj.control.mapper.WheelMapper` turns ``(v, ω)`` into one
  wheel-speed command per wheel drive (curvature-keeping limits); the limited
  ``(v, ω)`` is returned as the applied input, which the observer uses (anti-windup);
* **advance** — the floor friction schedule is applied, then ``h / dt`` physics steps run
  with the wheel commands held (zero-order hold).

Ground truth of the lumped disturbance, the mean of ``q̇ − T(θ) u`` over the control period
``[t_{k−1}, t_k]`` under the input that acted in it, ``u_{k−1}`` (recorded at tick ``k``,
zero at ``k = 0``; the observer's update at tick ``k`` covers the same period with the same
input)::

    d_true,k = (q_k − q_{k−1}) / h − (1/h) ∫ T(θ(t)) dt · u_{k−1}
             = (q_k − q_{k−1}) / h − [v c̄, v s̄, ω],
    c̄ = cos θ̄ · sinc(Δθ/2),  s̄ = sin θ̄ · sinc(Δθ/2)   (θ linear over the period,
                                                       θ̄ its midpoint, Δθ = θ_k − θ_{k−1})

Also recorded: the per-wheel longitudinal slip ratio
``(r ω_w − v_w) / max(|r ω_w|, |v_w|, 0.05 m/s)`` with ``v_w = v_x^body − ω_z y_w`` the
contact-point speed, the body side-slip velocity ``v_y^body``, the yaw-rate ratio (measured
/ applied ω), wheel speeds, commands, actuator torques, saturation, the force of the chain
on the hitch and the full ``qpos`` (for the video).

Faults end a simulation (``status: diverged``): a non-finite state, a MuJoCo error or
warning (bad qacc/qvel/qpos — MuJoCo then resets the simulation —, contact or constraint
buffer full), the base tilted more than 60° or lifted more than 0.5 m off the floor.
"""

from __future__ import annotations

import mujoco
import numpy as np

from ..control.kinematics import unwrap_towards
from ..errors import ConfigError
from ..world.couplings import hitch_force
from ..world.robot import clamp_speed_integrators
from .params import SimParams, build_mapper, check_batchable
from .steppers import BatchStepper, DataStepper

Array = np.ndarray

WARNINGS = {
    int(mujoco.mjtWarning.mjWARN_BADQACC): "bad qacc (unstable simulation)",
    int(mujoco.mjtWarning.mjWARN_BADQVEL): "bad qvel",
    int(mujoco.mjtWarning.mjWARN_BADQPOS): "bad qpos",
    int(mujoco.mjtWarning.mjWARN_CONTACTFULL): "contact buffer full",
    int(mujoco.mjtWarning.mjWARN_CNSTRFULL): "constraint buffer full",
}

_WARNING_COLS = np.array(list(WARNINGS))  # the columns of ``warnings`` that end a run

_WARNING_INFO = {  # what MuJoCo's warning ``lastinfo`` means
    int(mujoco.mjtWarning.mjWARN_BADQACC): "dof",
    int(mujoco.mjtWarning.mjWARN_BADQVEL): "dof",
    int(mujoco.mjtWarning.mjWARN_BADQPOS): "qpos index",
}


def yaw_of_quat(q: Array) -> Array:
    """Yaw of quaternions ``[w, x, y, z]`` (…, 4)."""
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    return np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def period_disturbance(q0: Array, q1: Array, u: Array, h: float) -> Array:
    """Mean lumped disturbance ``(1/h)∫(q̇ − T(θ)u) dt`` over one period with θ linear in t.

    ``q0``, ``q1`` (N, 3) are the poses at the period's ends, ``u`` (N, 2) the input held
    over it. ``(1/h)∫cos θ dt = cos θ̄ · sinc(Δθ/2)`` and likewise for sin (module docstring).
    """
    dq = q1 - q0
    mid = q0[:, 2] + 0.5 * dq[:, 2]
    s = np.sinc(dq[:, 2] / (2 * np.pi)) * u[:, 0]  # np.sinc(x) = sin(πx)/(πx)
    tu = np.empty_like(dq)  # the columns written in place (no column_stack per tick)
    tu[:, 0], tu[:, 1], tu[:, 2] = np.cos(mid) * s, np.sin(mid) * s, u[:, 1]
    return dq / h - tu


# ----------------------------------------------------------------------------- plant


class PhysicsPlant:
    """A batched :class:`~atcr_mj.engines.base.Plant` on MuJoCo (see the module docstring).

    ``params`` gives the world and drive of each simulation (:class:`SimParams`, e.g.
    ``SimParams.of(cfg)``); ``stepper`` is ``"data"`` (one MjData each) or ``"batch"``
    (``mujoco.batch``, ``nthread`` threads). The plant never sees a whole scenario config.
    """

    def __init__(self, params: list[SimParams], stepper: str = "data",
                 nthread: int = 0) -> None:
        self.params = list(params)
        check_batchable(self.params)
        self.n = len(self.params)
        self.stepper_kind, self.nthread = stepper, nthread

    # ------------------------------------------------------------------ set-up
    def reset(self, q0: Array) -> None:
        from ..world.scene import build_scene

        scenes = []
        for c, pose in zip(self.params, q0, strict=True):
            try:
                scenes.append(build_scene(c.robot, c.trolley, c.floor, c.trolleys, tuple(pose),
                                          c.parked))
            except ConfigError:  # already names its key (robot.spec, trolleys, ...)
                raise
            except ValueError as exc:
                field = "trolleys" if "trolley" in str(exc) else "floor"
                raise ConfigError(field, str(exc)) from None
        self.scenes = scenes
        info = self.info = scenes[0].info
        cfg = self.params[0]
        dt = scenes[0].model.opt.timestep
        ratio = cfg.h / dt
        if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
            raise ConfigError("control_dt", f"must be a whole multiple of the physics step "
                              f"{dt} s, got {cfg.h}")
        self.dt = dt
        base = info.base_body_id
        self.stepper = (BatchStepper(scenes, base, self.nthread) if self.stepper_kind == "batch"
                        else DataStepper(scenes, base))
        self.mapper = build_mapper(self.params, info)
        self.chi = self.mapper.chi
        self.act = np.asarray(info.wheel_actuator_ids)
        self.wdof = np.asarray(info.wheel_dof_adrs)
        self.y_w = np.where(info.wheel_left, 1.0, -1.0) * info.half_track  # lateral wheel pos.
        # per wheel: the actuator's force limit (the harness drive: robot.wheel_torque_limit)
        self.torque_limit = np.array([np.where(s.model.actuator_forcelimited[self.act] > 0,
                                               s.model.actuator_forcerange[self.act, 1], np.inf)
                                      for s in scenes])
        # the harness drive's PI integrators (activations), clamped once per tick (anti-windup)
        m0 = scenes[0].model
        self.clamp = info.drive == "harness"
        self.act_cols = np.asarray(m0.actuator_actadr[self.act])
        self.kp = np.array([[c.robot.speed_kp] for c in self.params])
        self.ki = np.array([[c.robot.speed_ki] for c in self.params])
        self.floor_ids = np.asarray(info.floor_geom_ids)
        self._mu_now: list[Array | None] = [None] * self.n
        # friction schedule: write every floor's μ once, then only at each run's step time
        self._mu_pending = list(range(self.n))
        self.alive = np.ones(self.n, dtype=bool)
        self.faults: list[str | None] = [None] * self.n
        self._theta = q0[:, 2].astype(float).copy()
        self.wheel_radius = info.wheel_radius
        self._qadr, self._dadr = info.base_qpos_adr, info.base_dof_adr
        self._wq = np.asarray(info.wheel_qpos_adrs)
        self.u_app = np.zeros((self.n, 2))
        self._d_true = np.zeros((self.n, 3))
        self.wheel_cmd = np.zeros((self.n, len(self.act)))
        self.limited = np.zeros(self.n, dtype=bool)
        self._warn0 = None
        self._read()

    # ------------------------------------------------------------------ sensing
    def _read(self) -> None:
        """The state after the last step: the true pose at the tick (``qpos``), velocities."""
        s = self.state = self.stepper.read()
        if self._warn0 is None:
            self._warn0 = s["warnings"].copy()
        qpos, qvel, a, d = s["qpos"], s["qvel"], self._qadr, self._dadr
        self._theta = unwrap_towards(yaw_of_quat(qpos[:, a + 3 : a + 7]), self._theta)
        q = self.q_true = np.empty((len(qpos), 3))  # a new array: advance() keeps the last
        q[:, 0], q[:, 1], q[:, 2] = qpos[:, a], qpos[:, a + 1], self._theta
        self.yaw_rate = qvel[:, d + 5].copy()  # free joint: body-frame angular velocity
        vel = qvel[:, d : d + 2]  # world-frame linear velocity of the base origin
        c, sn = np.cos(self._theta), np.sin(self._theta)
        vb = self.v_body = np.empty((len(qpos), 2))
        vb[:, 0], vb[:, 1] = c * vel[:, 0] + sn * vel[:, 1], -sn * vel[:, 0] + c * vel[:, 1]
        self.wheel_speed = qvel[:, self.wdof]
        self.torque = s["actuator_force"][:, self.act]

    def truth(self) -> dict[str, Array]:
        return {"q": self.q_true.copy(), "yaw_rate": self.yaw_rate,
                "wheel_angle": self.state["qpos"][:, self._wq],
                "wheel_left": self.info.wheel_left}

    # ------------------------------------------------------------------ actuation
    def apply(self, u_cmd: Array, t: float) -> Array:
        wheel, u_app, limited, _ = self.mapper(u_cmd)
        self.wheel_cmd, self.u_app, self.limited = wheel, u_app, limited
        ids = np.nonzero(self.alive)[0]
        self.stepper.set_ctrl(ids, self.act, wheel[ids])
        return u_app.copy()

    def advance(self, h: float) -> None:
        from ..world.floor import floor_friction_at

        ids = np.nonzero(self.alive)[0]
        pending = []
        for i in self._mu_pending:  # the floor friction schedule, written only when it changes
            fc = self.params[i].floor
            mu = floor_friction_at(float(self.state["time"][i]), fc, self.scenes[i].info.floor_mu)
            mu_now = self._mu_now[i]
            if mu_now is None or not np.array_equal(mu, mu_now):
                self.stepper.set_friction(int(i), self.floor_ids, mu)
                self._mu_now[i] = mu
            if fc.mu_step_time >= 0 and self.state["time"][i] < fc.mu_step_time:
                pending.append(i)  # its step is still to come
        self._mu_pending = pending
        q0, u = self.q_true, self.u_app  # the input that acts over this period
        errors = self.stepper.step(ids, max(1, int(round(h / self.dt))))  # h/dt substeps
        for i, msg in errors.items():
            self._kill(i, f"MuJoCo error: {msg}")
        self._read()
        if self.clamp:
            act = clamp_speed_integrators(self.stepper.act(self.act_cols)[ids],
                                          self.state["qpos"][ids][:, self._wq],
                                          self.wheel_cmd[ids], self.kp[ids], self.ki[ids],
                                          self.torque_limit[ids])
            self.stepper.set_act(ids, self.act_cols, act)
        self._d_true = period_disturbance(q0, self.q_true, u, h)

    # ------------------------------------------------------------------ records
    def d_true(self, t: float) -> Array:
        """``d_true`` of the period that has just ended (module docstring); zero at ``t = 0``."""
        return self._d_true

    def extras(self) -> dict[str, Array]:
        r = self.info.wheel_radius
        rw = r * self.wheel_speed
        v_w = self.v_body[:, :1] - self.yaw_rate[:, None] * self.y_w
        slip = (rw - v_w) / np.maximum(np.maximum(np.abs(rw), np.abs(v_w)), 0.05)
        w_app = self.u_app[:, 1]
        # measured / applied ω where |ω_app| > 0.1 (NaN elsewhere): divides only there
        ratio = np.divide(self.yaw_rate, w_app, out=np.full(len(w_app), np.nan),
                          where=np.abs(w_app) > 0.1)
        sat = self.limited | (np.abs(self.torque) >= 0.99 * self.torque_limit).any(axis=1)
        out = {
            "wheel_speed": self.wheel_speed, "wheel_cmd": self.wheel_cmd, "slip_long": slip,
            "lateral_vel": self.v_body[:, 1], "yaw_rate_ratio": ratio, "torque": self.torque,
            "saturated": sat.astype(float), "qpos": self.state["qpos"],
            "hitch_force": hitch_force(self.state["sensordata"], self.info),
        }
        if self.info.n_trolleys:
            out["trolley_xy"] = self.state["xpos"][:, np.asarray(self.info.trolley_body_ids), :2]
        return out

    def _kill(self, i: int, message: str) -> None:
        if self.alive[i]:
            self.alive[i] = False
            self.faults[i] = message

    def fault(self) -> list[str | None]:
        """Per-simulation fault message of this tick (``None`` = healthy); dead ones stay."""
        s = self.state
        finite = np.isfinite(s["qpos"]).all(axis=1) & np.isfinite(s["qvel"]).all(axis=1)
        grew = s["warnings"] - self._warn0
        zz = s["base_xmat"][:, 8]
        warned = (grew[:, _WARNING_COLS] > 0).any(axis=1)
        suspect = self.alive & (~finite | warned | (zz < 0.5) | (s["base_xpos"][:, 2] > 0.5))
        for i in np.nonzero(suspect)[0]:
            if not finite[i]:
                self._kill(int(i), "non-finite state")
                continue
            for w, text in WARNINGS.items():
                if grew[i, w] > 0:
                    where = _WARNING_INFO.get(w, "info")
                    self._kill(int(i), f"MuJoCo warning: {text} ({where} "
                                       f"{int(s['warning_info'][i, w])})")
                    break
            if not self.alive[i]:
                continue
            if zz[i] < 0.5:
                tilt = np.degrees(np.arccos(np.clip(zz[i], -1, 1)))
                self._kill(int(i), f"robot flipped (base tilt {tilt:.0f} deg)")
            elif s["base_xpos"][i, 2] > 0.5:
                self._kill(int(i), "robot left the floor")
        return list(self.faults)
