"""Size caps: the memory and wall time of a run, compare, sweep or verify, estimated before
anything starts.

    est = estimate([[cfg]])                        # one run: one batch of one config
    check(est, "duration", yes=args.yes)           # ConfigError: too big, or too long

What runs together is a *batch*: the configs of one closed loop (a single run is a batch of
one; a physics sweep's batch group, or a verify's kinematic group, shares one loop). Batches
run one after the other, so

* **memory** is the largest batch plus what every row keeps: a batch holds its trace,
  ``ticks × runs × recorded floats × 8`` bytes, twice (the recording buffer and its
  :meth:`~atcr_mj.trace.Trace.truncate` copy coexist at the end of the loop), the time-only
  arrays of the loop, and about 2 MB of MuJoCo model and data per physics simulation; a
  sweep or verify keeps each row's config and metrics record (:data:`ROW_BYTES`);
* **wall time** is the sum over batches of ``ticks × cost of one tick``, where a tick costs
  the Python of the loop once (:data:`KIN_TICK_S`, :data:`PHYS_TICK_S`; ``M`` times with
  ``observer_rate = physics``, whose sensing and observer run at each of the ``M`` plant
  steps), the plant steps (vectorised for the kinematic engine, per simulation for MuJoCo)
  and the per-simulation work, plus the NMPC's solves (:data:`NMPC_SOLVE_S` each: they run
  one simulation after the other, ``nmpc.rate`` per second), the video's frames and a sweep's
  row planning.

The constants are *conservative* (slower than measured, so that the estimate is an upper
bound on an idle machine); they were measured on the 2-core development machine with
``atcr-mj bench`` and short runs (``run.simulate``, ``simulate_many``,
``verify.runner.simulate_kinematic``) once the laws, the sensing model, the mapper and the
plant's per-tick math were compiled (issue 15): a single physics ``tow_circle`` run (3
trolleys, realistic sensing, 100 Hz control, 5 steps of 2 ms) took 0.30 ms per tick (about
34x real time; MuJoCo 32 µs per step, the harness ~0.14 ms); 0 / 10 trolleys 0.17 / 0.63 ms;
a batch of 32 on one thread 0.53 ms of Python per tick over the bare batch; a kinematic
``paper_circle`` run (1 kHz control, 4 RK4 steps of 0.25 ms) 0.037 ms per tick (27x real
time), 0.00024 ms more per RK4 step, a batch of 64 0.24 ms. The model gives 0.67 ms per tick
(physics, about 15x real time) and 0.084 ms (kinematic, 12x); it ignores threads and Ray
workers (both only make a command faster) and the kernels' first compile after an install
(about 10 s, once); each command adds :data:`STARTUP_S` (its imports and first model).
``tools/budget_check.py`` prints the estimate against the measured time of a run, a sweep,
a verify and the collection cycle (issue 27: within 2x of the CPU time; a loaded machine's
wall time is longer by its load).
Limits: a command whose peak (its largest batch plus its rows) needs more than
:data:`MEMORY_FRACTION` of the physical memory is refused; one whose estimate exceeds
:data:`WALL_LIMIT_S` needs ``--yes``. Today's normal commands stay inside: ``make demo``'s
compare and verify, the docs' sweeps (docs/results/index.md) and ``verify tow_circle`` with five
methods run without ``--yes``.
The NMPC's solves: a 40 s ``tow_circle`` run measured median 3.8 ms, mean 4.8 ms, p99 13 ms
per solve (801 solves, +3.6 s of its 10.1 s wall time over PPC+ASMDOB's 6.5 s), so
:data:`NMPC_SOLVE_S` = 6 ms; ``verify tow_circle --samples 16 --method nmpc+asmdob`` 2.5 s
per 15 s sample against 1.0 s for PPC+ASMDOB.
"""

from __future__ import annotations

import argparse
import math
import os
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

from .config import ScenarioConfig
from .engines.kinematic import KinematicPlant
from .errors import ConfigError
from .world.robot import physics_dt

WALL_LIMIT_S = 30 * 60.0
"""Estimated wall time beyond which ``--yes`` is needed (30 min)."""
MEMORY_FRACTION = 0.5
"""Largest share of the physical memory one command may need (refused beyond)."""

# ------------------------------------------------------------------ wall-time model (s)
KIN_TICK_S = 0.08e-3  # kinematic: the loop's Python per control tick (measured 0.030)
KIN_STEP_S = 0.001e-3  # one RK4 plant step, in the kernel (measured 0.00024)
KIN_SIM_S = 0.005e-3  # each further simulation of a batch, per tick (measured 0.0032)
PHYS_TICK_S = 0.2e-3  # physics: the loop's Python per control tick (measured 0.10)
PHYS_STEP_S = 0.06e-3  # one 2 ms MuJoCo step of the robot (bench: 32 µs with 3 trolleys)
PHYS_TROLLEY_STEP_S = 0.01e-3  # per towed trolley and step (0 / 10 trolleys: 0.17 / 0.63 ms)
PHYS_SIM_S = 0.02e-3  # each simulation's sensing, EKF and mapper per tick (0.013)
NMPC_SOLVE_S = 6e-3  # one NMPC solve (IPOPT, N = 20): tow_circle median 3.8, mean 4.8 ms
FRAME_S = 1 / 30  # one 640x480 video frame (measured 98 frames/s, EGL llvmpipe); x5 shadows
ROW_PLAN_S = 10e-3  # planning one sweep/verify row: config copy + validation (measured 5 ms)
STARTUP_S = 3.0  # once per command: the interpreter, the imports and the first model
"""Measured CPU (issue 27, numba's cache warm): ``atcr-mj list`` 2.4 s, a 0.1 s run 3.2 s
(tow_circle) and 2.3 s (paper_circle). Without it the estimate of a short command was a
third of its time (paper_circle's 10 s run: 0.84 s estimated, 3.4 s CPU)."""

# ------------------------------------------------------------------ memory model (bytes)
FLOAT_BYTES = 8
KIN_FLOATS = 42  # floats recorded per tick and run, kinematic (trace keys, measured)
PHYS_FLOATS = 73  # physics without trolleys (measured 73; 118 with 3, 223 with 10)
PHYS_TROLLEY_FLOATS = 15  # per trolley: 13 qpos + 2 trolley_xy
TIME_FLOATS = 16  # per tick, once per batch: times, reference p/v/a, rho, bound, t
TRACE_COPIES = 2  # the recording buffer and its truncate() copy
PHYS_SIM_BYTES = 2.5e6  # MjModel + MjData + spec of one simulation (measured ~2 MB)
ROW_BYTES = 16e3  # one sweep/verify row in memory: config (8 kB measured) + metrics record


@dataclass
class Estimate:
    """What a command will cost: its runs, control ticks, wall seconds and peak bytes."""

    runs: int = 0
    ticks: float = 0.0
    wall_s: float = 0.0
    memory_bytes: float = 0.0

    def describe(self) -> str:
        """``"4 runs, 4e+04 control ticks: ~1.2 min, ~35 MiB"`` (``"1e+08 rows to plan: …"``
        before a sweep's rows exist)."""
        what = (f"{self.runs:.3g} rows to plan" if not self.ticks else
                f"{self.runs} run{'s' if self.runs != 1 else ''}, {self.ticks:.3g} control ticks")
        return f"{what}: ~{fmt_seconds(self.wall_s)}, ~{fmt_bytes(self.memory_bytes)}"


def fmt_bytes(n: float) -> str:
    """``1.5 GiB``, ``35 MiB``, ``3.1e+05 GiB`` (3 significant figures)."""
    return f"{n / 2 ** 30:.3g} GiB" if n >= 2 ** 30 else f"{n / 2 ** 20:.3g} MiB"


def fmt_seconds(s: float) -> str:
    """``40 s``, ``12 min``, ``4.6 h``, ``3.2e+03 days``."""
    if s < 120:
        return f"{s:.2g} s"
    if s < 7200:
        return f"{s / 60:.3g} min"
    if s < 3 * 86400:
        return f"{s / 3600:.3g} h"
    return f"{s / 86400:.3g} days"


def add_yes(p: argparse.ArgumentParser) -> None:
    """The ``--yes`` option of run, compare, sweep and verify (documents the limits)."""
    p.add_argument("--yes", action="store_true",
                   help=f"run even if the estimated wall time is over {WALL_LIMIT_S / 60:g} "
                   "min (estimated before anything starts, from the runs' control ticks; a "
                   "command that needs more than half the physical memory is always "
                   "refused)")


def physical_memory() -> float:
    """Bytes of physical memory (``os.sysconf``; 8 GiB where it is unknown)."""
    try:
        return float(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (AttributeError, ValueError, OSError):  # pragma: no cover - not POSIX
        return 8.0 * 2 ** 30


def memory_limit() -> float:
    return MEMORY_FRACTION * physical_memory()


def _steps(cfg: ScenarioConfig) -> float:
    """Plant steps per control tick: RK4 steps (kinematic) or 2 ms MuJoCo steps."""
    if cfg.engine == "kinematic":
        return cfg.h / cfg.plant_dt
    return cfg.h / physics_dt(cfg.robot.spec)


STEPS_NAMED = 100  # plant steps per control tick above which the refusal names plant_dt


def blame(cfg: ScenarioConfig) -> tuple[str, str]:
    """``(field, what to shrink)`` for a refused run: ``plant_dt`` when the kinematic plant's
    sub-steps (:func:`_steps`) are what grew it (``plant_dt = 1e-9`` blamed the duration)."""
    steps = _steps(cfg)
    if cfg.engine == "kinematic" and steps > STEPS_NAMED:
        return "plant_dt", (f"the duration, or raise plant_dt ({steps:.3g} plant steps per "
                            f"control tick at plant_dt = {cfg.plant_dt:g} s)")
    return "duration", "the duration"


def frames(cfg: ScenarioConfig) -> float:
    """Video frames of one run: the video window within ``[0, duration]`` times the fps."""
    v = cfg.video
    window = min(cfg.duration, v.t_end) - max(0.0, v.t_start)
    return max(0.0, window) * v.fps + 1


def nmpc_solves(cfgs: Sequence[ScenarioConfig]) -> float:
    """The NMPC solves of a batch: per NMPC simulation one every ``round(1/(rate h))``
    control ticks (at least every tick), over its duration (0 for the other controllers)."""
    n = 0.0
    for c in cfgs:
        if c.controller == "nmpc":
            every = max(1, int(round(1.0 / (c.nmpc.rate * c.h))))
            n += math.floor(round(c.duration / c.h) / every) + 1
    return n


def stage_bytes(steps: float, n: int) -> float:
    """Bytes of the kinematic plant's block of RK4 stage disturbances
    (:meth:`~atcr_mj.engines.kinematic.KinematicPlant._stage_disturbance`): ``max(8, BLOCK /
    n)`` control periods of ``2 steps + 1`` stage times, each with ``n`` 3-vectors. It grows
    with the plant sub-steps (``plant_dt = 1e-9`` asked for 61 GiB), not with the duration."""
    periods = max(8, KinematicPlant.BLOCK // n)
    return periods * (2 * steps + 1) * (1 + 3 * n) * FLOAT_BYTES


def expected_duration(cfg: ScenarioConfig) -> float:
    """The simulated seconds a run is expected to last: its duration, or less when its
    supervisor ends it earlier (a collection cycle ends when it has departed; its
    :attr:`~atcr_mj.plugins.supervisors.SupervisorSpec.expected_s`)."""
    from .plugins.supervisors import supervisor_of  # registries: a run's, not budget's layer

    sup = supervisor_of(cfg)
    if sup is None or sup.expected_s is None:
        return cfg.duration
    return min(cfg.duration, sup.expected_s(cfg))


def batch_cost(cfgs: Sequence[ScenarioConfig], render: bool = False) -> tuple[float, float]:
    """``(wall seconds, peak bytes)`` of the configs that run as one closed loop (they share
    ``cfgs[0]``'s engine and time steps, as a batch does). ``render``: one video per run.
    The wall time counts the ticks a run is expected to last (:func:`expected_duration`),
    the memory those of its duration (the recording buffer is sized for it)."""
    c, n = cfgs[0], len(cfgs)
    ticks = max(c.duration for c in cfgs) / c.h + 1
    run_ticks = max(map(expected_duration, cfgs)) / c.h + 1
    steps = _steps(c)
    updates = steps if c.observer_rate == "physics" else 1.0  # sensing + observer per tick
    if c.engine == "kinematic":
        tick_s = KIN_TICK_S * updates + KIN_STEP_S * steps + KIN_SIM_S * (n - 1)
        floats, sim_bytes = KIN_FLOATS, stage_bytes(steps, n)
    else:
        step_s = PHYS_STEP_S + PHYS_TROLLEY_STEP_S * max(x.trolleys for x in cfgs)
        tick_s = PHYS_TICK_S * updates + n * (steps * step_s + PHYS_SIM_S)
        floats = PHYS_FLOATS + PHYS_TROLLEY_FLOATS * max(x.trolleys for x in cfgs)
        sim_bytes = PHYS_SIM_BYTES * n
    wall = run_ticks * tick_s + nmpc_solves(cfgs) * NMPC_SOLVE_S
    if render:
        for x in cfgs:
            v = x.video
            pixels = v.frame_shape[0] * v.frame_shape[1] / (640 * 480)
            wall += frames(x) * FRAME_S * pixels * (5 if v.shadows else 1)
    memory = (ticks * (n * floats * TRACE_COPIES + TIME_FLOATS) * FLOAT_BYTES + sim_bytes)
    return wall, memory


def estimate(batches: Iterable[Sequence[ScenarioConfig]], rows: int = 0,
             render: bool = False) -> Estimate:
    """The cost of ``batches`` run one after the other, plus ``rows`` planned rows kept in
    memory (a sweep's or verify's; 0 for run and compare), and the command's start
    (:data:`STARTUP_S`)."""
    est = Estimate(wall_s=STARTUP_S + rows * ROW_PLAN_S)
    peak = 0.0
    for b in batches:
        if not b:
            continue
        wall, memory = batch_cost(b, render)
        est.runs += len(b)
        est.ticks += len(b) * (max(c.duration for c in b) / b[0].h + 1)
        est.wall_s += wall
        peak = max(peak, memory)
    est.memory_bytes = peak + rows * ROW_BYTES
    return est


def plan_estimate(rows: float, per_row: ScenarioConfig | None = None) -> Estimate:
    """A lower bound for ``rows`` rows before they are planned (expanding a sweep costs
    :data:`ROW_PLAN_S` and :data:`ROW_BYTES` per row): their planning, and, given a
    representative validated config ``per_row``, its runs batched perfectly (each costing
    only its per-simulation work, the NMPC's solves included)."""
    rows = max(0.0, float(rows))
    est = Estimate(runs=int(min(rows, 2 ** 62)), wall_s=rows * ROW_PLAN_S,
                   memory_bytes=rows * ROW_BYTES)
    if per_row is not None:
        est.ticks = rows * (per_row.duration / per_row.h + 1)
        if per_row.engine == "kinematic":
            est.wall_s += est.ticks * KIN_SIM_S
        else:
            step_s = PHYS_STEP_S + PHYS_TROLLEY_STEP_S * per_row.trolleys
            est.wall_s += est.ticks * (_steps(per_row) * step_s + PHYS_SIM_S)
        est.wall_s += rows * nmpc_solves([per_row]) * NMPC_SOLVE_S
    return est


def check(est: Estimate, field: str, yes: bool = False, what: str = "the duration") -> None:
    """Refuse (:class:`ConfigError` naming ``field``) an estimate that does not fit in
    memory, or, unless ``yes``, one longer than :data:`WALL_LIMIT_S`; ``what`` names what
    to shrink."""
    limit = memory_limit()
    if not est.memory_bytes <= limit:
        raise ConfigError(field, f"needs ~{fmt_bytes(est.memory_bytes)} of memory "
                          f"({est.describe()}), more than the limit of {fmt_bytes(limit)} "
                          f"(half the physical memory); allowed: shorten {what}")
    if not yes and not est.wall_s <= WALL_LIMIT_S:
        raise ConfigError(field, f"estimated wall time ~{fmt_seconds(est.wall_s)} "
                          f"({est.describe()}) is over the {WALL_LIMIT_S / 60:g} min limit; "
                          f"allowed: --yes to run it anyway, or shorten {what}")


def check_plan(rows: float, field: str, yes: bool = True, per_row: ScenarioConfig | None = None,
               what: str = "the grid") -> None:
    """Before a sweep or verify plans its ``rows``: refuse what cannot even be planned in
    memory, and (unless ``yes``) what the lower bound of :func:`plan_estimate` already puts
    over the time limit, so that a huge grid is refused in a second, not after its
    expansion."""
    check(plan_estimate(rows, per_row), field, yes, what)


def check_rows(rows: Sequence, batches_of: Callable[[list], list[list]], out: Path,
               field: str, yes: bool = False, what: str = "the grid") -> Estimate:
    """The exact check of planned rows (``.id``, ``.cfg``; a sweep's or verify's): the rows
    not yet finished in ``out/rows.jsonl`` (a resumed call runs only those), batched by
    ``batches_of`` as the backend will run them; returns the estimate."""
    from .sweep.store import read_rows  # a cycle: sweep imports this module

    done = {k for k, v in read_rows(Path(out) / "rows.jsonl").items()
            if v.get("status") != "error"}
    todo = [r for r in rows if r.id not in done]
    est = estimate(([r.cfg for r in b] for b in batches_of(todo)), rows=len(rows))
    check(est, field, yes, what)
    return est
