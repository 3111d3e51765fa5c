"""``atcr-mj bench``: how fast the harness runs against MuJoCo itself, in one process.

Every measurement simulates the same scene — the robot towing 3 trolleys of the
``tow_circle`` scenario (100 Hz control, 2 ms physics, so 5 substeps per control tick) —
for the same simulated seconds, in ``nsim`` simulations whose floor friction is spread over
``μ ∈ [0.3, 0.9]`` (one compiled model each). Only the stepping phase is compared: the
setup (compiling the scenes, creating the batch or the ``MjData``) is the same for every
variant and is reported apart, as ``setup``.

  a  bare batch    ``mujoco.batch.Batch`` over the ``nsim`` models with constant wheel
                   commands, one ``step(nstep=5)`` per control tick and no Python work in
                   between: the limit of any batched harness on this machine.
  b  closed loop   the harness itself: ``closed_loop`` on ``PhysicsPlant(stepper="batch")``
                   — controller (PPC), observer (ASMDOB), wheel mapper, sensing, fault
                   checks and the trace, all batched over the simulations in numpy.
  c  naive loop    what a user would write without the harness: one ``MjData`` per
                   simulation, and per tick and per simulation read the sensors, call that
                   simulation's own controller, observer and mapper (``N = 1`` objects),
                   write ``ctrl``, ``mj_step(nstep=5)`` and record about as much as (b).
  d  threads       (a), and (b), on 1 thread and on ``nthread`` threads (0 = all CPUs).
  e  single run    one ``atcr-mj run --engine mujoco`` (``run.simulate``'s steps: one
                   config, ``DataStepper``, the full harness) against a bare ``mj_step``
                   loop of the same model with constant controls.

Ratios, from the medians of ``repeats`` repetitions (the variants are interleaved within a
repetition, so a noisy neighbour slows them alike)::

  closed_loop_over_bare   b / a      harness overhead on top of the batch   (target ≤ 1.10)
  naive_over_closed_loop  c / b      what the harness saves a user          (target ≥ 1.8)
  thread_speedup          a₁ / aₙ    the batch on 1 thread over n threads   (target ≥ 1.8)
  single_run_overhead     e / e_bare the harness on one run                 (target ≤ 1.5)

(targets for 2 cores; they are reported, never asserted). Wall seconds are what a user waits
for, but on a shared machine another process stretches them at random — and a thread pool
is only as fast as its most delayed thread. Two more views help: ``best_ratios`` use the
fastest repetition of each variant (``timeit``'s convention: the least disturbed run), and
``cpu_ratios`` repeat the comparisons in CPU seconds (``time.process_time``, the work of all
the process's threads; a and b both on 1 thread) and give the harness's Python time per
control tick, ``harness_python_ms_per_tick`` for the batch of ``nsim`` and
``single_run_python_ms_per_tick`` for one run. ``render`` is the frame rate of
:func:`atcr_mj.render.video.measure_render_fps` at 640×480 with the default video settings,
or the reason no OpenGL backend works.

The defaults — ``nsim 32``, ``seconds 4``, ``repeats 3`` — take about 2¼ minutes on 2 cores
(the naive loop and the 1-thread runs take two thirds of it); ``--no-render`` skips the
frame rate, ``--nthread`` sets the "all threads" count::

  atcr-mj bench --json renders/bench.json
  >>> from atcr_mj.bench import run_bench
  >>> res = run_bench(nsim=2, seconds=0.2, repeats=1, render=False)   # doctest: +SKIP
  >>> res["ratios"]["closed_loop_over_bare"]                          # doctest: +SKIP
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np

from . import scenarios
from .config import ScenarioConfig, validate

Array = np.ndarray

SCENARIO = "tow_circle"
MU_RANGE = (0.3, 0.9)
DEFAULTS = {"nsim": 32, "seconds": 4.0, "repeats": 3}
U_CONST = (0.6, 0.2)  # the tow circle's steady (v, ω): R = 3 m at 0.6 m/s
TARGETS = {"closed_loop_over_bare": ("<=", 1.10), "naive_over_closed_loop": (">=", 1.8),
           "thread_speedup": (">=", 1.8), "single_run_overhead": ("<=", 1.5)}


# ----------------------------------------------------------------------------- set-up


def configs(nsim: int, seconds: float, engine: str = "batch") -> list[ScenarioConfig]:
    """``nsim`` tow_circle configs of ``seconds`` each, floor μ spread over ``MU_RANGE``."""
    mus = np.linspace(*MU_RANGE, nsim) if nsim > 1 else np.array([scenarios.get(SCENARIO)
                                                                 .floor.mu])
    out = []
    for i, mu in enumerate(mus):
        c = scenarios.get(SCENARIO)
        c.engine, c.duration, c.seed = engine, float(seconds), i
        c.floor.mu = float(mu)
        out.append(validate(c))
    return out


def cpu_count() -> int:
    """CPUs this process may run on (the affinity mask when the OS has one)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def _ticks(cfg: ScenarioConfig) -> int:
    return int(round(cfg.duration / cfg.h))


def _scenes(cfgs: list[ScenarioConfig]):
    """Compiled scenes at each config's start pose (as ``PhysicsPlant.reset`` builds them)."""
    from .world.scene import build_scene

    return [build_scene(c.robot, c.trolley, c.floor, c.trolleys,
                        (c.initial.x, c.initial.y, c.initial.theta)) for c in cfgs]


def _substeps(cfg: ScenarioConfig, model) -> int:
    return int(round(cfg.h / model.opt.timestep))


def _mapper(cfg: ScenarioConfig, info, n: int = 1):
    """The harness's wheel mapper for ``cfg`` (calibrated track factor, limits)."""
    from .control.mapper import WheelMapper, chi_of_mu, load_calibration

    mc = cfg.mapper
    chi = (mc.track_factor if mc.track_factor > 0
           else float(chi_of_mu(cfg.floor.mu, load_calibration())))
    m = WheelMapper(info.wheel_radius, info.track, np.full(n, chi),
                    mc.wheel_speed_max or cfg.robot.wheel_speed_limit, mc.wheel_accel_max, cfg.h)
    m.reset(n)
    return m


def _const_wheels(cfgs, scenes) -> Array:
    """Constant wheel commands ``(N, 4)`` for ``U_CONST``: the robot drives the circle."""
    rows = []
    for c, s in zip(cfgs, scenes, strict=True):
        m = _mapper(c, s.info)
        w = np.clip(m.sides(np.array([U_CONST])), -m.speed_max, m.speed_max)[0]
        rows.append([w[0], w[1], w[0], w[1]])
    return np.array(rows)


class _Clock:
    """Wall and CPU seconds of a setup phase and of the stepping phase that follows it.

    CPU seconds (``time.process_time``: all threads of the process) are the work done; on a
    shared machine they do not grow when another process takes the CPU, wall seconds do.
    """

    def __init__(self) -> None:
        self.t0, self.c0 = time.perf_counter(), time.process_time()
        self.t_setup, self.c_setup = self.t0, self.c0

    def setup_done(self) -> None:
        self.t_setup, self.c_setup = time.perf_counter(), time.process_time()

    def result(self) -> dict[str, float]:
        end, cend = time.perf_counter(), time.process_time()
        return {"setup": self.t_setup - self.t0, "loop": end - self.t_setup,
                "loop_cpu": cend - self.c_setup}


# ----------------------------------------------------------------------------- (a) (e) bare


def bare_batch(cfgs: list[ScenarioConfig], nthread: int = 0) -> dict[str, float]:
    """(a): ``Batch.step(nstep=substeps)`` per tick with constant controls, nothing else."""
    import mujoco.batch

    clock = _Clock()
    scenes = _scenes(cfgs)
    models = [s.model for s in scenes]
    batch = mujoco.batch.Batch(models[0], len(models), nthread=nthread)
    batch.set_models(models)
    batch.bind("sensordata")  # as the harness binds before stepping
    batch.reset()
    ctrl = batch.bind("ctrl")
    ctrl[:, np.asarray(scenes[0].info.wheel_actuator_ids)] = _const_wheels(cfgs, scenes)
    nstep, K = _substeps(cfgs[0], models[0]), _ticks(cfgs[0])
    step = batch.step
    clock.setup_done()
    for _ in range(K):
        step(nstep=nstep)
    return clock.result()


def bare_mj_step(cfg: ScenarioConfig) -> dict[str, float]:
    """(e) baseline: ``mj_step(nstep=substeps)`` per tick on one ``MjData``, constant ctrl."""
    import mujoco

    clock = _Clock()
    (scene,) = _scenes([cfg])
    model, data = scene.model, scene.make_data()
    data.ctrl[np.asarray(scene.info.wheel_actuator_ids)] = _const_wheels([cfg], [scene])[0]
    nstep, K = _substeps(cfg, model), _ticks(cfg)
    mj_step = mujoco.mj_step
    clock.setup_done()
    for _ in range(K):
        mj_step(model, data, nstep=nstep)
    return clock.result()


# ----------------------------------------------------------------------------- (b) (e) harness


def _timed_plant(cfgs, stepper: str, nthread: int, clock: _Clock):
    """A ``PhysicsPlant`` whose ``reset`` (scene compile, stepper set-up) ends the setup."""
    from .engines.physics import PhysicsPlant

    class TimedPlant(PhysicsPlant):
        def reset(self, q0: Array) -> None:
            super().reset(q0)
            clock.setup_done()

    return TimedPlant(cfgs, stepper=stepper, nthread=nthread)


def harness(cfgs: list[ScenarioConfig], stepper: str = "batch",
            nthread: int = 0) -> dict[str, float]:
    """(b), and (e) with one config and ``stepper="data"``: the steps of ``run.simulate``
    (``simulate_many`` for a batch) with the full closed loop and trace."""
    from .run import loop_on

    clock = _Clock()
    trace = loop_on(cfgs, _timed_plant(cfgs, stepper, nthread, clock))
    out = clock.result()
    out["diverged"] = float(sum(f is not None for f in trace.faults))
    return out


# ----------------------------------------------------------------------------- (c) naive


def naive_loop(cfgs: list[ScenarioConfig]) -> dict[str, float]:
    """(c): the loop a user writes — per tick, per simulation, its own N = 1 objects."""
    import mujoco

    from .control.kinematics import unwrap_towards
    from .engines.physics import yaw_of_quat
    from .factory import make_controller, make_funnel, make_observer, make_reference
    from .run import initial_state

    clock = _Clock()
    n, c0 = len(cfgs), cfgs[0]
    scenes = _scenes(cfgs)
    models = [s.model for s in scenes]
    datas = [s.make_data() for s in scenes]
    info = scenes[0].info
    reference, funnel = make_reference(c0), make_funnel(c0)
    ctrls = [make_controller(c, funnel) for c in cfgs]
    obs = [make_observer(c) for c in cfgs]
    maps = [_mapper(c, s.info) for c, s in zip(cfgs, scenes, strict=True)]
    q0 = [initial_state(c, ctrls[i], reference) for i, c in enumerate(cfgs)]
    for i in range(n):
        ctrls[i].reset(q0[i])
        obs[i].reset(q0[i])
    adr = {k: (info.sensor_adr[k], info.sensor_adr[k] + info.sensor_dim[k])
           for k in ("base_pos", "base_quat", "base_linvel", "base_gyro")}
    act, wdof = np.asarray(info.wheel_actuator_ids), np.asarray(info.wheel_dof_adrs)
    trol = np.asarray(info.trolley_body_ids)
    nstep, K = _substeps(c0, models[0]), _ticks(c0)
    nq = models[0].nq
    rec = {name: np.full((K + 1, n) + shape, np.nan) for name, shape in (
        ("q", (3,)), ("p_ref", (2,)), ("phi", ()), ("e", (3,)), ("u", (2,)),
        ("u_applied", (2,)), ("d_true", (3,)), ("d_hat", (3,)), ("wheel_speed", (4,)),
        ("wheel_cmd", (4,)), ("torque", (4,)), ("qpos", (nq,)), ("trolley_xy", (len(trol), 2)))}
    theta = [float(q[0, 2]) for q in q0]
    u_app = [np.zeros((1, 2)) for _ in range(n)]
    step = mujoco.mj_step
    clock.setup_done()
    for k in range(K + 1):
        t = k * c0.h
        ref = reference.sample(t)
        for i in range(n):
            d = datas[i]
            sd = d.sensordata
            pos = sd[adr["base_pos"][0]:adr["base_pos"][1]]
            theta[i] = float(unwrap_towards(yaw_of_quat(sd[adr["base_quat"][0]:
                                                           adr["base_quat"][1]]), theta[i]))
            q = np.array([[pos[0], pos[1], theta[i]]])
            d_hat, d_hat_dot = obs[i].update(q, u_app[i])
            out = ctrls[i](t, q, ref, d_hat, d_hat_dot)
            wheel, u_app[i], _, _ = maps[i](out.u)
            d.ctrl[act] = wheel[0]
            vel = sd[adr["base_linvel"][0]:adr["base_linvel"][1]]
            wz = sd[adr["base_gyro"][0] + 2]
            v, w = u_app[i][0]
            r = rec
            r["q"][k, i] = q[0]
            r["p_ref"][k, i] = ref.p[0]
            r["phi"][k, i] = out.phi[0]
            r["e"][k, i] = out.e[0]
            r["u"][k, i] = out.u[0]
            r["u_applied"][k, i] = u_app[i][0]
            r["d_true"][k, i] = (vel[0] - v * math.cos(theta[i]),
                                 vel[1] - v * math.sin(theta[i]), wz - w)
            r["d_hat"][k, i] = d_hat[0]
            r["wheel_speed"][k, i] = d.qvel[wdof]
            r["wheel_cmd"][k, i] = wheel[0]
            r["torque"][k, i] = d.actuator_force[act]
            r["qpos"][k, i] = d.qpos
            r["trolley_xy"][k, i] = d.xpos[trol, :2]
            if k < K:
                step(models[i], d, nstep=nstep)
    return clock.result()


# ----------------------------------------------------------------------------- the bench


def render_fps(frames: int = 90) -> dict:
    """Frames/s of the video renderer at 640×480 (default settings), or why it cannot run."""
    from .render.video import RenderUnavailable, measure_render_fps

    try:
        fps = measure_render_fps(n_frames=frames, width=640, height=480)
    except RenderUnavailable as exc:
        return {"available": False, "reason": str(exc)}
    return {"available": True, "fps": fps, "width": 640, "height": 480, "frames": frames,
            "backend": os.environ.get("MUJOCO_GL", "")}


def _median(xs: list[float]) -> float:
    return float(statistics.median(xs))


def _ratios(s: dict[str, float]) -> dict[str, float]:
    """The four ratios of the issue from one set of timings (medians or best)."""
    return {
        "closed_loop_over_bare": s["closed_loop"] / s["bare_batch"],
        "naive_over_closed_loop": s["naive_loop"] / s["closed_loop"],
        "thread_speedup": s["bare_batch_1thread"] / s["bare_batch"],
        "single_run_overhead": s["single_run_harness"] / s["single_run_bare"],
    }


def run_bench(nsim: int = DEFAULTS["nsim"], seconds: float = DEFAULTS["seconds"],
              repeats: int = DEFAULTS["repeats"], nthread: int = 0, render: bool = True,
              render_frames: int = 90, closed_loop_threads: bool = True,
              log=None) -> dict:
    """Run every measurement ``repeats`` times; return ``{"ratios", "timings", "config",
    "render"}`` (see the module docstring). ``log`` gets one line per measurement."""
    import mujoco

    if nsim < 1 or seconds <= 0 or repeats < 1:
        raise ValueError("nsim and repeats must be >= 1 and seconds > 0")
    say = log or (lambda _msg: None)
    many, one = configs(nsim, seconds), configs(1, seconds, engine="mujoco")
    n_all = nthread if nthread > 0 else cpu_count()
    tasks = {
        "bare_batch": lambda: bare_batch(many, nthread),
        "closed_loop": lambda: harness(many, "batch", nthread),
        "naive_loop": lambda: naive_loop(many),
        "bare_batch_1thread": lambda: bare_batch(many, 1),
        "single_run_harness": lambda: harness(one, "data"),
        "single_run_bare": lambda: bare_mj_step(one[0]),
    }
    if closed_loop_threads:
        tasks["closed_loop_1thread"] = lambda: harness(many, "batch", 1)
    # warm-up: imports, calibration file, first compile; not recorded
    short = configs(min(nsim, 2), 0.05)
    bare_batch(short, nthread), harness(short), naive_loop(short)
    harness(short[:1], "data"), bare_mj_step(short[0])
    runs: dict[str, list[dict[str, float]]] = {k: [] for k in tasks}
    for r in range(repeats):
        for name, fn in tasks.items():
            res = fn()
            runs[name].append(res)
            say(f"rep {r + 1}/{repeats} {name:<20} loop {res['loop']:7.3f} s  "
                f"cpu {res['loop_cpu']:7.3f} s  setup {res['setup']:6.3f} s")
    timings = {}
    for name, rs in runs.items():
        loops, setups, cpus = ([x[k] for x in rs] for k in ("loop", "setup", "loop_cpu"))
        timings[name] = {"loop_s": loops, "setup_s": setups, "loop_cpu_s": cpus,
                         "median_loop_s": _median(loops), "median_setup_s": _median(setups),
                         "median_loop_cpu_s": _median(cpus), "min_loop_s": min(loops)}
        if "diverged" in rs[0]:
            timings[name]["diverged"] = int(rs[-1]["diverged"])
    med = {k: v["median_loop_s"] for k, v in timings.items()}
    cpu = {k: v["median_loop_cpu_s"] for k, v in timings.items()}
    ratios = _ratios(med)
    if closed_loop_threads:
        ratios["closed_loop_thread_speedup"] = med["closed_loop_1thread"] / med["closed_loop"]
    best_ratios = _ratios({k: v["min_loop_s"] for k, v in timings.items()})
    # the same comparisons in CPU seconds (work, insensitive to other processes); the
    # closed loop's own work is its 1-thread run when measured (no thread-pool spinning)
    cl = "closed_loop_1thread" if closed_loop_threads else "closed_loop"
    cpu_ratios = {
        "closed_loop_over_bare": cpu[cl] / cpu["bare_batch_1thread"],
        "naive_over_closed_loop": cpu["naive_loop"] / cpu[cl],
        "single_run_overhead": cpu["single_run_harness"] / cpu["single_run_bare"],
        "harness_python_ms_per_tick": 1e3 * (cpu[cl] - cpu["bare_batch_1thread"])
        / _ticks(many[0]),
        "single_run_python_ms_per_tick": 1e3 * (cpu["single_run_harness"]
                                                - cpu["single_run_bare"]) / _ticks(one[0]),
    }
    nstep = _substeps(many[0], _scenes(many[:1])[0].model)
    steps = nsim * _ticks(many[0]) * nstep
    return {
        "ratios": ratios,
        "best_ratios": best_ratios,
        "cpu_ratios": cpu_ratios,
        "timings": timings,
        "throughput": {k: steps / med[k] for k in ("bare_batch", "closed_loop", "naive_loop",
                                                    "bare_batch_1thread")},
        "render": render_fps(render_frames) if render else {"available": False,
                                                              "reason": "not measured"},
        "config": {"scenario": SCENARIO, "nsim": nsim, "seconds": seconds, "repeats": repeats,
                   "nthread": nthread, "threads_used": n_all, "cpu_count": os.cpu_count(),
                   "cpus_available": cpu_count(), "mujoco": mujoco.__version__,
                   "floor_mu": list(MU_RANGE), "substeps": nstep, "ticks": _ticks(many[0]),
                   "physics_steps": steps},
    }


def format_report(res: dict) -> str:
    """Human-readable lines: config, median timings, ratios against their targets, render."""
    c = res["config"]
    lines = [f"atcr-mj bench: {c['scenario']}, nsim {c['nsim']}, {c['seconds']} s simulated, "
             f"{c['repeats']} repeats, {c['threads_used']} threads of {c['cpus_available']} "
             f"CPUs, mujoco {c['mujoco']}"]
    for name, t in res["timings"].items():
        lines.append(f"  {name:<22} {t['median_loop_s']:8.3f} s  (setup "
                     f"{t['median_setup_s']:.3f} s)")
    for name, val in res["ratios"].items():
        op, goal = TARGETS.get(name, ("", None))
        ok = "" if goal is None else (" ok" if (val <= goal if op == "<=" else val >= goal)
                                      else " MISSED")
        tgt = "" if goal is None else f"  target {op} {goal}{ok}"
        lines.append(f"  {name:<28} {val:6.2f}{tgt}")
    br = res.get("best_ratios", {})
    if br:
        lines.append("  from the fastest repetitions: " + ", ".join(
            f"{k} {v:.2f}" for k, v in br.items()))
    cr = res.get("cpu_ratios", {})
    if cr:
        lines.append("  in CPU seconds (work; robust to other processes): " + ", ".join(
            f"{k} {v:.2f}" for k, v in cr.items()))
    r = res["render"]
    lines.append(f"  render 640x480: {r['fps']:.1f} frames/s ({r['backend']})" if r["available"]
                 else f"  render: unavailable ({r['reason']})")
    return "\n".join(lines)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", type=Path, help="write ratios, timings and config to this file")
    p.add_argument("--nsim", type=int, default=DEFAULTS["nsim"],
                   help="simulations per batch (default %(default)s)")
    p.add_argument("--seconds", type=float, default=DEFAULTS["seconds"],
                   help="simulated seconds per run (default %(default)s)")
    p.add_argument("--repeats", type=int, default=DEFAULTS["repeats"],
                   help="repetitions; ratios use medians (default %(default)s)")
    p.add_argument("--nthread", type=int, default=0,
                   help="threads of the batch, 0 = all CPUs (default %(default)s)")
    p.add_argument("--no-render", action="store_true", help="skip the render frame rate")
    p.add_argument("--render-frames", type=int, default=90, help="frames to time (default 90)")


def cli(args: argparse.Namespace) -> int:
    from .run import write_json

    res = run_bench(args.nsim, args.seconds, args.repeats, args.nthread,
                    render=not args.no_render, render_frames=args.render_frames,
                    log=lambda m: print(m, file=sys.stderr, flush=True))
    print(format_report(res))
    if args.json:
        write_json(Path(args.json), res)
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    ap = argparse.ArgumentParser(prog="atcr-mj bench")
    add_arguments(ap)
    raise SystemExit(cli(ap.parse_args()))
