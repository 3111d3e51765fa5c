"""Physics engines: ``mujoco`` (one MjData per simulation) and ``batch`` (``mujoco.batch``).

One plant, :class:`PhysicsPlant`, advances ``N`` simulations that share a compiled model
structure (same robot, number of trolleys and floor tiles: :mod:`atcr_mj.batching`); each
simulation has its own world and drive parameters (:class:`~atcr_mj.engines.params.SimParams`:
friction, masses, contact stiffness, armature, PI gains, …), compiled into its own
``MjModel``, and the plant's per-row arrays (PI gains and torque limits of the anti-windup,
hitch constants, ``χ``, friction schedule) are read per simulation. Two steppers
(:mod:`atcr_mj.engines.steppers`) move them and expose the same ``(N, …)`` arrays, so every
line of sensing, mapping and recording below is shared.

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

The per-tick math (pose, body velocities and slip ratios from the read state, ``d_true``,
the yaw-rate ratio and saturation, the fault screen) is :mod:`atcr_mj.engines.readout`: a
few numba kernels, each a loop over the rows, writing into the plant's own buffers
(docs/background/method.md, deviation 12); MuJoCo access stays in the steppers.

Faults end a simulation (``status: diverged``): a non-finite state, a MuJoCo error or any
MuJoCo warning (:data:`WARNINGS`: bad qacc/qvel/qpos — MuJoCo then resets the simulation —,
bad ctrl — MuJoCo zeroes a NaN command and the robot stood still, ``ok`` —, contact or
constraint buffer full, ...), the base tilted more than 60° or lifted more than 0.5 m off the
floor.
"""

from __future__ import annotations

import mujoco
import numpy as np

from ..errors import ConfigError
from ..world.couplings import HitchGauge
from ..world.floor import floor_friction_at
from .params import SimParams, build_mapper, check_batchable, check_structure
from .readout import after_step, extras_into, read_rows, suspect_rows
from .steppers import BatchStepper, DataStepper

Array = np.ndarray

_WARNING_TEXT = {
    "mjWARN_BADQACC": "bad qacc (unstable simulation)",
    "mjWARN_BADQVEL": "bad qvel",
    "mjWARN_BADQPOS": "bad qpos",
    "mjWARN_CONTACTFULL": "contact buffer full",
    "mjWARN_CNSTRFULL": "constraint buffer full",
    "mjWARN_BADCTRL": "bad ctrl (a NaN, Inf or huge actuator command)",
    "mjWARN_INERTIA": "inertia matrix too close to singular",
}
WARNINGS = {int(getattr(mujoco.mjtWarning, name)): _WARNING_TEXT.get(name, name)
            for name in dir(mujoco.mjtWarning) if name.startswith("mjWARN_")}
"""Every MuJoCo warning ends the run as ``diverged`` (docs/exit-codes.md: a run with a MuJoCo
warning is not a result), each with its text; one this table does not know by its enum name."""

# the columns of ``warnings`` that end a run
_WARNING_COLS = np.array(list(WARNINGS), dtype=np.int64)

_WARNING_INFO = {  # what MuJoCo's warning ``lastinfo`` means
    int(mujoco.mjtWarning.mjWARN_BADQACC): "dof",
    int(mujoco.mjtWarning.mjWARN_BADQVEL): "dof",
    int(mujoco.mjtWarning.mjWARN_BADQPOS): "qpos index",
}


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
        from ..world.scene import build_scene  # MuJoCo: when a physics run needs it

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
        check_structure([s.model for s in scenes])  # one structure: set_models, stacked reads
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
        a = self.act  # the wheels' ctrl columns: a slice where consecutive (no fancy index)
        consecutive = a.size > 0 and np.array_equal(a, np.arange(a[0], a[0] + a.size))
        self._ctrl_cols = slice(int(a[0]), int(a[0]) + a.size) if consecutive else a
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
        self._wq = np.asarray(info.wheel_qpos_adrs, dtype=np.int64)
        # the per-tick kernels' constants, packed once (see read_rows)
        self._adr = np.concatenate([[self._qadr, self._dadr], self.wdof, self.act]).astype(
            np.int64)
        self._wk = np.concatenate([[self.wheel_radius], self.y_w]).astype(float)
        self._hitch = HitchGauge([s.info for s in scenes])  # each row its own drawbar
        self._trolley_ids = np.asarray(info.trolley_body_ids, dtype=np.int64)
        self.u_app = np.zeros((self.n, 2))
        self._d_true = np.zeros((self.n, 3))
        self.wheel_cmd = np.zeros((self.n, len(self.act)))
        self.limited = np.zeros(self.n, dtype=bool)
        self._ids = np.arange(self.n)  # the live rows (updated by _kill)
        self._hit, self._n_suspect = np.zeros(self.n, dtype=bool), -1  # -1: not screened
        self._wheel_left = np.asarray(info.wheel_left, dtype=bool)
        # the per-tick kernels write into these buffers (no new arrays per tick); the pose
        # has two, the last period's start and its end, swapped each period
        n, nw = self.n, len(self.act)
        self._q_pair = [np.zeros((n, 3)), np.zeros((n, 3))]
        self.yaw_rate, self.v_body = np.zeros(n), np.zeros((n, 2))
        self.wheel_speed, self.torque, self._slip, self.wheel_angle = (
            np.zeros((n, nw)) for _ in range(4))
        self._ratio, self._sat, self._hitch_force = np.zeros(n), np.zeros(n), np.zeros(n)
        self._trolley_xy = np.zeros((n, len(self._trolley_ids), 2))
        self._read()

    # ------------------------------------------------------------------ sensing
    def _read(self) -> None:
        """The state after reset: the true pose at the tick (``qpos``), velocities."""
        s = self.state = self.stepper.read()
        self._warn0 = s["warnings"].copy()
        self.q_true = self._q_pair[0]
        read_rows(s["qpos"], s["qvel"], s["actuator_force"], self._adr, self._wk, self._theta,
                   self._wq, self.q_true, self.yaw_rate, self.v_body, self.wheel_speed,
                   self.torque, self._slip, self.wheel_angle)

    def truth(self) -> dict[str, Array]:
        """This tick's truth (copies: the plant's buffers change with the next period)."""
        return {"q": self.q_true.copy(), "yaw_rate": self.yaw_rate.copy(),
                "wheel_angle": self.wheel_angle.copy(), "wheel_left": self._wheel_left}

    # ------------------------------------------------------------------ actuation
    def apply(self, u_cmd: Array, t: float) -> Array:
        wheel, u_app, limited, _ = self.mapper(u_cmd)
        self.wheel_cmd, self.u_app, self.limited = wheel, u_app, limited
        ids = self._ids
        self.stepper.set_ctrl(ids, self._ctrl_cols, wheel if len(ids) == self.n else wheel[ids])
        return u_app.copy()

    def advance(self, h: float) -> None:
        ids = self._ids
        if self._mu_pending:
            self._friction_schedule()
        errors = self.stepper.step(ids, max(1, int(round(h / self.dt))))  # h/dt substeps
        for i, msg in errors.items():
            self._kill(i, f"MuJoCo error: {msg}")
        # read the new state into the buffers, clamp the harness drive's PI integrators
        # (anti-windup, the live rows), d_true of the period under the input that acted
        s = self.state = self.stepper.read()
        act = s["act"] if self.stepper.live else s["act"].copy()
        q_prev, self.q_true = self.q_true, self._q_pair[self._q_pair[0] is self.q_true]
        self._n_suspect = after_step(
            s["qpos"], s["qvel"], s["actuator_force"], act, self._adr, self._wk, self._theta,
            self._wq, q_prev, self.u_app, float(h), self.clamp, self.act_cols, self.wheel_cmd,
            self.kp, self.ki, self.torque_limit, self.alive, self.q_true, self.yaw_rate,
            self.v_body, self.wheel_speed, self.torque, self._slip, self.wheel_angle,
            self._d_true, s["warnings"], self._warn0, _WARNING_COLS, s["base_xmat"],
            s["base_xpos"], self._hit)
        if self.clamp and not self.stepper.live:  # N > 1 MjData: write the clamp back
            self.stepper.set_act(ids, self.act_cols, act[ids][:, self.act_cols])

    def _friction_schedule(self) -> None:
        """Write each pending run's floor friction when it changes (once at the start, then
        at its step time); a run leaves the list once its step is behind it."""
        pending = []
        for i in self._mu_pending:
            fc = self.params[i].floor
            mu = floor_friction_at(float(self.state["time"][i]), fc, self.scenes[i].info.floor_mu)
            mu_now = self._mu_now[i]
            if mu_now is None or not np.array_equal(mu, mu_now):
                self.stepper.set_friction(int(i), self.floor_ids, mu)
                self._mu_now[i] = mu
            if fc.mu_step_time >= 0 and self.state["time"][i] < fc.mu_step_time:
                pending.append(i)  # its step is still to come
        self._mu_pending = pending

    # ------------------------------------------------------------------ records
    def d_true(self, t: float) -> Array:
        """``d_true`` of the period that has just ended (module docstring); zero at ``t = 0``."""
        return self._d_true

    def extras(self) -> dict[str, Array]:
        """This tick's per-run values for the trace (the plant's buffers: valid until the
        next period; measured / applied ω where |ω_app| > 0.1, NaN elsewhere; saturation as
        0/1)."""
        s, g = self.state, self._hitch
        extras_into(self.yaw_rate, self.u_app, self.limited, self.torque, self.torque_limit,
                s["sensordata"], g.cols, g.k, s["xpos"], self._trolley_ids, self._ratio,
                self._sat, self._hitch_force, self._trolley_xy)
        out = {
            "wheel_speed": self.wheel_speed, "wheel_cmd": self.wheel_cmd,
            "slip_long": self._slip, "lateral_vel": self.v_body[:, 1],
            "yaw_rate_ratio": self._ratio, "torque": self.torque, "saturated": self._sat,
            "qpos": s["qpos"], "hitch_force": self._hitch_force,
        }
        if self.info.n_trolleys:
            out["trolley_xy"] = self._trolley_xy
        return out

    def _kill(self, i: int, message: str) -> None:
        if self.alive[i]:
            self.alive[i] = False
            self.faults[i] = message
            self._ids = np.nonzero(self.alive)[0]

    def fault(self) -> list[str | None]:
        """Per-simulation fault message of this tick (``None`` = healthy); dead ones stay."""
        if not self._n_suspect:  # the common case: the step's own screen found none
            return list(self.faults)
        s, warn0 = self.state, self._warn0
        assert warn0 is not None  # set by the first read
        for i in suspect_rows(s["qpos"], s["qvel"], s["warnings"], warn0, _WARNING_COLS,
                           s["base_xmat"], s["base_xpos"], self.alive):  # rarely any
            i = int(i)
            if not (np.isfinite(s["qpos"][i]).all() and np.isfinite(s["qvel"][i]).all()):
                self._kill(i, "non-finite state")
                continue
            grew, zz = s["warnings"][i] - warn0[i], s["base_xmat"][i, 8]
            for w, text in WARNINGS.items():
                if grew[w] > 0:
                    where = _WARNING_INFO.get(w, "info")
                    self._kill(i, f"MuJoCo warning: {text} ({where} "
                                  f"{int(s['warning_info'][i, w])})")
                    break
            if not self.alive[i]:
                continue
            if zz < 0.5:
                tilt = np.degrees(np.arccos(np.clip(zz, -1, 1)))
                self._kill(i, f"robot flipped (base tilt {tilt:.0f} deg)")
            elif s["base_xpos"][i, 2] > 0.5:
                self._kill(i, "robot left the floor")
        return list(self.faults)
