"""(h) where a control tick's time goes: one run's loop with each stage of the tick timed.

:func:`stage_profile` builds the loop :func:`atcr_mj.run.simulate` runs (``make_plant``,
``make_loop``, ``closed_loop``) and times, on those objects only (no class is patched), the
calls a tick makes::

    controller    the control law (PPC: funnel transform, eqs. (30)–(34), φ̇)
    observer      the disturbance observer's update (ASMDOB: eqs. (6)–(14))
    sensing       the sensing model (sensors and the EKF; a copy when perfect)
    mapper        plant.apply: (v, ω) → wheel commands, saturation (kinematic: the clip)
    physics       the plant's integration itself: MuJoCo's step (the stepper's ``step``),
                  or the RK4 of the kinematic plant
    plant         the rest of plant.advance, plus truth and fault: reading MuJoCo's state,
                  the friction schedule, the speed-integrator clamp, d_true of the period
    record        Loop.record: the plant's extras, the trace row (the time-only columns
                  and the true error are formed once at the end, in the loop's time)
    loop          everything else: the loop's own bookkeeping (observe's checks, the tick
                  record, the while loop), what is left of the wall time

Each figure is exclusive (a stage nested in another is not counted twice) and in µs per
control tick; they add up to ``total``, the loop's wall time per tick (the run's setup —
scene compile, the first reset — is not in it). The timer costs ~0.3 µs per timed call,
about 3 µs per tick, counted in the stage it wraps. Of ``repeats`` runs, the one of median
total time is reported.

>>> from atcr_mj.bench.stages import stage_profile
>>> from atcr_mj.bench.sweeps import kinematic_config
>>> prof = stage_profile(kinematic_config(0.5), repeats=1)
>>> sorted(prof["us_per_tick"])                                # µs per tick, by stage
['controller', 'loop', 'mapper', 'observer', 'physics', 'plant', 'record', 'sensing', 'total']
"""

from __future__ import annotations

import time
from collections import defaultdict
from collections.abc import Callable
from typing import Any, cast

from ..control.controller import Controller
from ..engines.base import closed_loop
from ..run import make_loop, make_plant

STAGES = ("controller", "observer", "sensing", "mapper", "physics", "plant", "record", "loop")


class _Timer:
    """Exclusive wall time per stage: a timed call nested in another (the physics step in
    plant.advance, the observer in a sub-stepped period) is subtracted from its parent."""

    def __init__(self) -> None:
        self.total: dict[str, float] = defaultdict(float)
        self._inner = [0.0]  # time of the timed calls inside the running one

    def timed(self, f: Callable, stage: str) -> Callable:
        def call(*args: Any, **kwargs: Any) -> Any:
            self._inner.append(0.0)
            t0 = time.perf_counter()
            try:
                return f(*args, **kwargs)
            finally:
                dt = time.perf_counter() - t0
                self.total[stage] += dt - self._inner.pop()
                self._inner[-1] += dt
        return call

    def wrap(self, obj: Any, name: str, stage: str) -> None:
        """Time ``obj.name`` (an instance attribute shadows the bound method)."""
        setattr(obj, name, self.timed(getattr(obj, name), stage))


class _TimedController:
    """The controller with its ``__call__`` timed (``closed_loop`` calls the object)."""

    def __init__(self, controller: Any, timer: _Timer) -> None:
        self._controller = controller
        self._call = timer.timed(controller.__call__, "controller")

    def __call__(self, *args: Any) -> Any:
        return self._call(*args)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._controller, name)


def _one(cfg) -> tuple[dict[str, float], int]:
    """One timed run of ``cfg``: the exclusive seconds per stage and the ticks recorded."""
    timer = _Timer()
    plant = make_plant(cfg)
    loop, controller = make_loop([cfg], plant)
    reset = plant.reset

    def timed_reset(q0) -> None:  # the scene compile and the stepper: setup, not a tick
        reset(q0)
        stepper = getattr(plant, "stepper", None)
        if stepper is not None:  # physics: MuJoCo's step, inside plant.advance
            timer.wrap(stepper, "step", "physics")

    plant.reset = timer.timed(timed_reset, "setup")
    # kinematic: advance is the RK4 itself; physics: the rest of advance is the plant's
    timer.wrap(plant, "advance", "physics" if cfg.engine == "kinematic" else "plant")
    for name in ("truth", "fault", "d_true"):
        timer.wrap(plant, name, "plant")
    timer.wrap(plant, "apply", "mapper")
    timer.wrap(loop.observer, "update", "observer")
    timer.wrap(loop, "record", "record")
    make_sensing = loop.make_sensing

    def timed_sensing(p):
        sensing = make_sensing(p)
        timer.wrap(sensing, "update", "sensing")
        return sensing

    loop.make_sensing = timed_sensing
    t0 = time.perf_counter()
    trace = closed_loop(loop, cast(Controller, _TimedController(controller, timer)))
    wall = time.perf_counter() - t0
    seconds = {s: timer.total[s] for s in STAGES if s != "loop"}
    seconds["loop"] = wall - timer.total["setup"] - sum(seconds.values())
    assert trace.lengths is not None  # closed_loop's trace has them
    return seconds, int(trace.lengths.max())


def stage_profile(cfg, repeats: int = 3) -> dict:
    """Each stage's µs per tick (module docstring) in the median of ``repeats`` runs of
    ``cfg`` (the run of median total time, so the stages still add up to its total):
    ``{"us_per_tick": {stage: µs, …, "total": µs}, "ticks", "engine", "repeats"}``."""
    if repeats < 1:
        raise ValueError("repeats must be >= 1")
    runs = sorted((_one(cfg) for _ in range(repeats)), key=lambda r: sum(r[0].values()))
    seconds, ticks = runs[(repeats - 1) // 2]
    us = {s: 1e6 * seconds[s] / ticks for s in STAGES}
    us["total"] = 1e6 * sum(seconds.values()) / ticks
    return {"us_per_tick": us, "ticks": ticks, "engine": cfg.engine, "repeats": repeats}
