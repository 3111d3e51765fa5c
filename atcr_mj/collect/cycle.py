"""The collection cycle: approach, dock, latch, tow, release, depart — one physics run.

The cycle is one :class:`~atcr_mj.engines.base.Loop` (the same tick as every run: sensing,
observer, controller, wheel mapper, recording) with a supervisor between its ticks that
switches phases, legs and the docking arm::

    approach  track the approach path to the pre-dock pose P (collect/plan.py), planned from
              the coarse (lidar-map) estimate of the trolley; inside dock.fine_range the
              camera's marker frames are fused (collect/marker.py: coarse to fine)
    align     the base turns in place (v = 0) until its heading against the trolley's axis,
              as the fused estimate has it, is the attempt's viewpoint (0 for the first,
              marker.viewpoint_turn for a retry) within dock.align_tol; from here on the
              base's command is the supervisor's (:meth:`Supervisor.command`): it stands
              and holds that heading
    dock      attempt a: mink IK each tick drives the arm's hitch to the tow point as the
              fused estimate has it in the base frame that tick (the frames go on: visual
              servoing, collect/ik.py); when the IK has converged and the arm has arrived
              at rest, the latch closes if the TRUE pin-to-tow-point alignment is inside
              (dock.tol_pos, dock.tol_yaw), else the attempt failed
    retract   after a failed attempt (missed latch, IK stalled = beyond reach, or
              dock.attempt_timeout_s): the arm retracts, the base settles, aligns to a new
              viewpoint (another bearing: another bias) and a new attempt starts, up to
              dock.retries; then the cycle fails with the reason
    tow       the latch (connect equality) is on; a new leg tows the trolley to dock.dropoff
    depart    dock.settle_s after the tow path has ended (at rest) at the drop-off, the latch
              opens, the arm retracts and a last leg drives dock.depart metres on

Each leg (approach, tow, depart) has its own reference and its own funnel, restarted at the
leg's first tick (:meth:`Loop.retarget`); the controller sees the leg's time. The base is
never in the IK: mink moves the arm only (collect/ik.py says why), and backing off is the
arm retracting and the base turning in place to the new viewpoint — the tracking
controllers drive forwards only.

The heading requirement (:func:`atcr_mj.collect.fit.heading_requirement`): the largest
heading against the trolley's axis at which the whole position funnel at P keeps the tow
point in reach; the alignment holds it, ``docking.predock`` reports it kept or broken.

The run records, per tick, the phase (:data:`PHASES` index), the attempt, the arm's joint
positions, velocities and commands, the IK's residual, the true pin-to-eye alignment and the
latch state; :mod:`atcr_mj.collect.metrics` reads them (the trace's ``meta["docking"]`` adds
the attempts' reasons in words).
"""

from __future__ import annotations

import copy
import functools
import math
from dataclasses import dataclass, field, replace
from typing import Any

import mujoco
import numpy as np

from ..config import ScenarioConfig
from ..control.kinematics import wrap_angle
from ..control.reference import WaypointPath
from ..engines.base import Tick, closed_loop
from ..engines.params import SimParams
from ..engines.readout import yaw_of_quat
from ..run import make_loop, model_hashes
from ..trace import Trace
from ..world.docking_arm import arm_geometry, step_towards, tip_x
from ..world.parked import TOW_SITE
from . import marker, plan
from .fit import heading_requirement

PHASES = ("approach", "dock", "retract", "tow", "depart", "done", "failed", "align")
IK_TOL = 0.002  # m: the IK's own residual (on the perceived target) that ends reaching
ARRIVED = (0.002, 0.005, 0.002)  # arm joint tracking error (m, rad, m) that counts as arrived
STILL = 0.01  # arm joint speed (m/s, rad/s) below which an arrived arm counts as at rest
HOLD_END_S = 0.5  # s at rest after the depart leg, and after a failure, before the run ends
ALIGN_GAIN = 2.0  # 1/s: the spot turn's heading gain (a 0.5 s time constant; design choice)
ALIGN_HOLD_S = 0.3  # s inside dock.align_tol that end the alignment
ALIGN_TIMEOUT_S = 5.0  # s after which an attempt starts unaligned (reported)
BEFORE_TOW = ("approach", "align", "dock", "retract")  # the phases the camera looks in


@dataclass
class Attempt:
    """One docking attempt: its start, viewpoint and heading, then how it ended."""

    start: float
    viewpoint: float  # the heading offset it aligned to (rad)
    heading: float  # the true heading against the trolley's axis at its start (rad)
    aligned: bool  # the alignment ended inside dock.align_tol (not on its timeout)
    noise: np.ndarray = field(default_factory=lambda: np.zeros(3))  # perception error at
    # the end [tow point dx, dy (base frame, m), dyaw (rad)]
    frames: int = 0  # camera frames fused by the end
    end: float = math.nan
    outcome: str = ""
    reason: str | None = None
    pos_err: float = math.nan
    yaw_err: float = math.nan
    best: float = math.inf
    best_t: float = 0.0


@dataclass
class Supervisor:
    """The phase machine between the loop's ticks (module docstring); one simulation. An
    :class:`~atcr_mj.engines.base.Supervisor` of :func:`~atcr_mj.engines.base.closed_loop`."""

    cfg: ScenarioConfig
    plant: Any  # PhysicsPlant with a DataStepper (the latch is MjData.eq_active)
    loop: Any  # engines.base.Loop
    controller: Any
    approach_end: float  # leg time at which the approach path ends
    phase: str = "approach"
    attempts: list[Attempt] = field(default_factory=list)
    leg_end: float = math.inf  # leg time at which the current tow/depart path ends
    t_phase: float = 0.0
    latch_t: float | None = None
    reason: str | None = None
    finished: bool = False

    def __post_init__(self) -> None:
        from . import ik  # mink: imported when a cycle runs, not when a config is checked

        scene = self.plant.scenes[0]
        self.info, self.model = scene.info, scene.model
        self.data = self.plant.stepper.datas[0]
        self.arm = self.info.arm
        self._qadr, self._dadr = np.asarray(self.arm.qpos_adrs), np.asarray(self.arm.dof_adrs)
        self._act = np.asarray(self.arm.actuator_ids)
        self.ik = ik.DockIK(self.cfg.h)
        self.stall = (ik.STALL_PROGRESS, ik.STALL_WINDOW_S)  # (m, s): less progress = stalled
        self.home = np.zeros(3)
        self.cmd = self.home.copy()
        self.ik.reset(self.home)
        self.ik_err = math.nan
        self._tow_site = self.model.site(TOW_SITE).id
        self.camera = marker.Camera(self.cfg.dock, self.cfg.seed)
        self.requirement = heading_requirement_of(self.cfg)
        self.target, self._inside = 0.0, math.inf
        self.ref: float | None = None  # the spot turn's heading reference δ_ref (command)

    # ------------------------------------------------------------------ geometry
    def alignment(self) -> tuple[float, float]:
        """The true pin-to-tow-point distance (m) and hitch-to-tow yaw error (rad), from the
        current ``qpos`` (``mj_kinematics``: after ``mj_step`` the sites are a substep old)."""
        d = self.data
        mujoco.mj_kinematics(self.model, d)
        hs, ts = self.arm.hitch_site_id, self._tow_site
        dist = float(np.linalg.norm(d.site_xpos[hs] - d.site_xpos[ts]))
        xh, xt = d.site_xmat[hs].reshape(3, 3)[:, 0], d.site_xmat[ts].reshape(3, 3)[:, 0]
        yaw = float(wrap_angle(np.arctan2(xh[1], xh[0]) - np.arctan2(-xt[1], -xt[0])))
        return dist, yaw

    def parked(self) -> np.ndarray:
        """The parked trolley frame's true pose (x, y, yaw) in the world."""
        a, qp = self.info.parked_qpos_adr, self.data.qpos
        return np.array([qp[a], qp[a + 1], float(yaw_of_quat(qp[a + 3:a + 7]))])

    def arm_q(self) -> np.ndarray:
        return self.data.qpos[self._qadr]  # fancy indexing: a copy

    def arm_qd(self) -> np.ndarray:
        return self.data.qvel[self._dadr]

    def heading(self) -> float:
        """The base's true heading against the trolley's axis, ``δ = θ − ψ`` (rad)."""
        return float(wrap_angle(self.plant.q_true[0][2] - self.parked()[2]))

    def perceived(self) -> np.ndarray:
        """The trolley frame as the robot sees it now, in the base frame (fine or coarse:
        :meth:`marker.Camera.estimate`)."""
        return self.camera.estimate(self.plant.q_true[0], self.parked())

    def command(self, out: Any) -> Any:
        """The base's command: the controller's ``out`` on the legs; from the alignment to
        the latch (or the failure) a spot turn, ``v = 0``, tracking a heading reference
        ``δ_ref`` against the trolley's axis as the estimate has it: ``δ_ref`` runs from
        the heading at the alignment's start to the target at 0.8 ``dock.align_rate``,
        ``ω = δ̇_ref + ALIGN_GAIN (δ_ref − δ̂)``. Its reference heading in the world,
        ``φ = θ + δ_ref − δ̂``, is recorded as the controller's ``φ``: the heading funnel
        judges this tracking, the heading requirement the true heading."""
        if self.phase not in ("align", "dock", "retract", "failed"):
            return out
        d_hat, rate, h = -float(self.perceived()[2]), self.cfg.dock.align_rate, self.cfg.h
        if self.ref is None:
            self.ref = d_hat
        step = float(np.clip(wrap_angle(self.target - self.ref), -0.8 * rate * h,
                             0.8 * rate * h))
        self.ref += step
        w = float(np.clip(step / h + ALIGN_GAIN * wrap_angle(self.ref - d_hat), -rate, rate))
        phi = np.array([self.plant.q_true[0][2] + self.ref - d_hat])
        e = out.e.copy()  # its own heading error θ̂ − φ, on the new φ
        e[0, 2] = wrap_angle(out.phi[0] + out.e[0, 2] - phi[0])
        return replace(out, u=np.array([[0.0, w]]), phi=phi, phi_dot=np.array([step / h]),
                       e=e)

    # ------------------------------------------------------------------ phases
    def _align(self, t: float) -> None:
        """Turn to the next attempt's viewpoint (:func:`marker.viewpoint_turn`). A retry
        restarts the fusion: the miss says the last viewpoint's estimate is off by more
        than the capture radius, and keeping its frames keeps most of its bias (measured,
        short course, seed 4, dock.marker_error_scale 4, frames kept: 18.8, 19.0, 14.5,
        15.2 mm of tow-point error over four viewpoints, all missed)."""
        self.target = marker.viewpoint_turn(len(self.attempts), self.cfg.dock.viewpoint_turn)
        if self.attempts:
            self.camera.fusion = marker.Fusion()
        self.phase, self.t_phase, self._inside, self.ref = "align", t, math.inf, None

    def _aligning(self, t: float) -> None:
        ramped = self.ref is not None and abs(self.ref - self.target) < 1e-9
        if ramped and abs(wrap_angle(self.target + self.perceived()[2])) < self.cfg.dock.align_tol:
            self._inside = min(self._inside, t)
        else:
            self._inside = math.inf
        if t - self._inside >= ALIGN_HOLD_S or t - self.t_phase >= ALIGN_TIMEOUT_S:
            self._attempt(t, t - self._inside >= ALIGN_HOLD_S)

    def _attempt(self, t: float, aligned: bool) -> None:
        """Start an attempt from the viewpoint the base has turned to."""
        self.attempts.append(Attempt(t, self.target, self.heading(), aligned))
        self.ik.reset(self.arm_q())
        self.phase, self.t_phase = "dock", t

    def _end_attempt(self, t: float, outcome: str, reason: str | None) -> None:
        at = self.attempts[-1]
        at.end, at.outcome, at.reason = t, outcome, reason
        at.noise = self.camera.error(self.plant.q_true[0], self.parked())
        at.frames = self.camera.fusion.frames
        at.pos_err, at.yaw_err = self.alignment()
        if outcome != "latched":
            self.phase, self.t_phase = "retract", t

    def after(self, tick: Tick, k: int) -> None:
        """Decide the transitions of tick ``k`` (time ``tick.t``) and command the arm."""
        t, dock, q_est = tick.t, self.cfg.dock, tick.q[0]
        tau = t - self.loop.t_leg
        if self.phase in BEFORE_TOW:
            self.camera.frame(t, self.plant.q_true[0], self.parked())
        if self.phase == "approach" and tau >= self.approach_end + dock.settle_s:
            self._align(t)
        elif self.phase == "align":
            self._aligning(t)
        elif self.phase == "dock":
            self._reach(t, k, q_est)
        elif self.phase == "retract":
            self._toward(self.home)
            if (np.abs(self.arm_q() - self.home) < ARRIVED).all() and \
                    t - self.t_phase >= dock.settle_s:
                if len(self.attempts) <= dock.retries:
                    self._align(t)
                else:
                    self.phase, self.reason = "failed", self.attempts[-1].reason
                    self.t_phase = t
        elif self.phase == "tow" and tau >= self.leg_end + dock.settle_s:
            self.data.eq_active[self.info.latch_eq_id] = 0
            self._leg(plan.depart_waypoints(q_est, dock), k, "depart")
        elif self.phase == "depart":
            self._toward(self.home)
            if tau >= self.leg_end + HOLD_END_S:
                self.phase, self.finished = "done", True
        elif self.phase == "failed" and t - self.t_phase >= HOLD_END_S:
            self.finished = True
        self.plant.stepper.set_ctrl([0], self._act, self.cmd[None])

    def _toward(self, goal: np.ndarray) -> None:
        """Move the arm's setpoints towards ``goal`` at its velocity limits (the servos
        themselves do not limit speed: models/docking_arm.xml)."""
        self.cmd = step_towards(self.cmd, goal, self.cfg.h, self.arm.vmax)

    def _reach(self, t: float, k: int, q_est: np.ndarray) -> None:
        dock, at = self.cfg.dock, self.attempts[-1]
        self.ik.set_trolley(self.perceived().tolist())
        st = self.ik.step()
        self.cmd, self.ik_err = np.asarray(st.q, float).copy(), float(st.pos_err)
        if st.pos_err < at.best - self.stall[0]:
            at.best, at.best_t = st.pos_err, t
        arrived = ((np.abs(self.arm_q() - self.cmd) < ARRIVED).all()
                   and (np.abs(self.arm_qd()) < STILL).all())
        if st.pos_err < IK_TOL and arrived:
            dist, yaw = self.alignment()
            if dist <= dock.tol_pos and abs(yaw) <= dock.tol_yaw:
                self._end_attempt(t, "latched", None)
                self.data.eq_active[self.info.latch_eq_id] = 1
                self.latch_t = t
                self._leg(plan.tow_waypoints(q_est, dock), k, "tow")
            else:
                self._end_attempt(t, "missed", f"latch missed: pin {dist:.3f} m / yaw "
                                  f"{yaw:+.3f} rad from the tow point (tolerance "
                                  f"{dock.tol_pos:g} m, {dock.tol_yaw:g} rad)")
        elif t - at.best_t >= self.stall[1] and st.pos_err > IK_TOL:
            why = self.ik.reason(st.pos_err, st.yaw_err, IK_TOL)
            self._end_attempt(t, "unreachable", f"tow point out of the arm's reach: {why} "
                              f"(IK stalled {st.pos_err:.3f} m short after "
                              f"{t - at.start:.1f} s)")
        elif t - at.start >= dock.attempt_timeout_s:
            self._end_attempt(t, "timeout", f"no latch within {dock.attempt_timeout_s:g} s "
                              f"(IK residual {st.pos_err:.3f} m)")

    def _leg(self, waypoints: list[list[float]], k: int, phase: str) -> None:
        """Start the leg ``phase`` along ``waypoints`` at tick ``k + 1``."""
        dock, r = self.cfg.dock, self.cfg.reference
        ref = WaypointPath(waypoints, dock.speed, r.accel, dock.lat_accel)
        self.loop.retarget(ref, k + 1)
        retarget = getattr(self.controller, "retarget", None)  # one with its own preview
        if retarget is not None:
            retarget(ref)
        self.controller.reset(self.loop.q)
        self.leg_end, self.phase = ref.duration, phase

    # ------------------------------------------------------------------ records
    def extras(self) -> dict[str, np.ndarray]:
        dist, yaw = self.alignment()
        return {"dock_phase": np.array([PHASES.index(self.phase)], float),
                "dock_attempt": np.array([len(self.attempts)], float),
                "arm_q": self.arm_q()[None], "arm_qd": self.arm_qd()[None],
                "arm_cmd": self.cmd[None],
                "ik_err": np.array([self.ik_err if self.phase == "dock" else math.nan]),
                "dock_pos_err": np.array([dist]), "dock_yaw_err": np.array([yaw]),
                "latched": np.array([float(self.data.eq_active[self.info.latch_eq_id])]),
                "parked_pose": self.parked()[None]}

    def summary(self) -> dict:
        """``meta["docking"]``: the attempts in words (metrics add the numbers)."""
        return {"success": self.latch_t is not None and self.phase == "done",
                "reason": self.reason if self.latch_t is None else None,
                "heading_requirement_rad": self.requirement,
                "attempts": [{"start_s": a.start, "end_s": a.end, "outcome": a.outcome,
                              "reason": a.reason, "pos_err_m": a.pos_err,
                              "yaw_err_rad": a.yaw_err, "viewpoint_rad": a.viewpoint,
                              "heading_rad": a.heading, "aligned": a.aligned,
                              "frames": a.frames,
                              "perception_error": a.noise.tolist()} for a in self.attempts]}


def predock_distance(cfg: ScenarioConfig) -> float:
    """``d``: base origin to tow point at the pre-dock pose (plan.py), from the arm's MJCF."""
    return -tip_x(cfg.dock.reach_nominal) + cfg.dock.standoff


def heading_requirement_of(cfg: ScenarioConfig) -> float:
    """The cycle's pre-dock heading requirement (rad, :func:`fit.heading_requirement`): its
    position funnel's final width ``ε ρ∞`` at its planned pre-dock distance."""
    bound = (np.asarray(cfg.funnel.eps, float) * np.asarray(cfg.funnel.rho_inf, float))[:2]
    return _requirement(predock_distance(cfg), float(bound[0]), float(bound[1]))


@functools.lru_cache(maxsize=64)
def _requirement(d: float, bx: float, by: float) -> float:
    """Cached: 0.6 s of bisections, the same for every row of a sweep (measured)."""
    return heading_requirement(d, np.array([bx, by]), arm_geometry().contains)


def plan_cycle(cfg: ScenarioConfig) -> tuple[ScenarioConfig, WaypointPath, np.ndarray]:
    """The config of the run (its reference = the approach path planned from the perceived
    trolley, its start facing along it), the approach path and the true parked pose.
    Raises ``ValueError`` for a path that cannot be built (the approach's or the tow leg's,
    which is planned here from the planned pre-dock pose to check the drop-off early)."""
    dock = cfg.dock
    true = plan.parked_pose(dock, cfg.seed)
    seen = plan.perceived_pose(true, dock, cfg.seed, 0)
    d = predock_distance(cfg)
    start = np.array([cfg.initial.x, cfg.initial.y])
    way = plan.approach_waypoints(start, seen, d, dock)
    plan.tow_waypoints(plan.predock_pose(seen, d), dock)
    run_cfg = copy.deepcopy(cfg)
    r = run_cfg.reference
    r.kind, r.waypoints, r.speed, r.lat_accel = "waypoints", way, dock.speed, dock.lat_accel
    path = WaypointPath(way, r.speed, r.accel, r.lat_accel)
    v = path.sample(0.5).v[0]
    run_cfg.initial.theta = float(np.arctan2(v[1], v[0]))
    return run_cfg, path, true


def simulate_cycle(cfg: ScenarioConfig, progress: bool = False) -> Trace:
    """Run the collection cycle of ``cfg`` (``dock.enabled``, validated: :func:`run.simulate`
    calls this through :data:`atcr_mj.collect.supervisor.COLLECT`) and return its trace."""
    from ..engines.physics import PhysicsPlant  # MuJoCo: when a physics run needs it

    run_cfg, path, _ = plan_cycle(cfg)  # run.simulate validated cfg (this very plan too)
    params = replace(SimParams.of(run_cfg), parked=plan.parked_tuple(cfg.dock, cfg.seed))
    plant = PhysicsPlant([params], stepper="data")
    loop, controller = make_loop([run_cfg], plant)
    sups: list[Supervisor] = []

    def supervise(lp) -> Supervisor:
        sups.append(Supervisor(run_cfg, plant, lp, controller, path.duration))
        return sups[0]

    trace = closed_loop(loop, controller, progress, supervise)
    sup = sups[0]
    summary = sup.summary()
    if not summary["success"] and summary["reason"] is None:
        summary["reason"] = (f"physics fault at {trace.fault_time:g} s in phase {sup.phase}: "
                             f"{trace.fault}" if trace.fault else
                             f"cycle time limit {cfg.duration:g} s reached in phase "
                             f"{sup.phase}")
    trace.meta["docking"] = summary
    trace.meta["model_sha256"] = model_hashes(plant)[0]
    return trace
