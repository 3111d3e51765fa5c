"""What every measurement shares: the configs, compiled scenes, constant wheel commands and
the setup/loop :class:`Clock`."""

from __future__ import annotations

import os
import time
from typing import TypedDict

import numpy as np

from .. import scenarios
from ..config import ScenarioConfig
from ..engines.params import SimParams, build_mapper
from ..preflight import validate

Array = np.ndarray

SCENARIO = "tow_circle"
MU_RANGE = (0.3, 0.9)


class BenchDefaults(TypedDict):
    nsim: int
    seconds: float
    repeats: int


DEFAULTS: BenchDefaults = {"nsim": 32, "seconds": 4.0, "repeats": 3}
U_CONST = (0.6, 0.2)  # the tow circle's steady (v, ω): R = 3 m at 0.6 m/s
TARGETS = {"closed_loop_over_bare": ("<=", 1.10), "naive_over_closed_loop": (">=", 1.8),
           "thread_speedup": (">=", 1.8), "single_run_overhead": ("<=", 1.5),
           "sweep_over_bare": ("<=", 1.25), "kinematic_realtime": (">=", 30.0)}


def mus(nsim: int) -> Array:
    """The bench's ``nsim`` floor frictions: spread over ``MU_RANGE`` (one: the scenario's)."""
    return np.linspace(*MU_RANGE, nsim) if nsim > 1 else np.array([scenarios.get(SCENARIO)
                                                                  .floor.mu])


def configs(nsim: int, seconds: float, engine: str = "batch") -> list[ScenarioConfig]:
    """``nsim`` tow_circle configs of ``seconds`` each, floor μ spread over ``MU_RANGE``."""
    out = []
    for i, mu in enumerate(mus(nsim)):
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


def ticks(cfg: ScenarioConfig) -> int:
    """Control ticks of one run of ``cfg``."""
    return int(round(cfg.duration / cfg.h))


def compile_scenes(cfgs: list[ScenarioConfig]):
    """Compiled scenes at each config's start pose (as ``PhysicsPlant.reset`` builds them)."""
    from ..world.scene import build_scene  # MuJoCo: when a physics run needs it

    return [build_scene(c.robot, c.trolley, c.floor, c.trolleys,
                        (c.initial.x, c.initial.y, c.initial.theta)) for c in cfgs]


def substeps(cfg: ScenarioConfig, model) -> int:
    """Physics steps per control tick."""
    return int(round(cfg.h / model.opt.timestep))


def make_mapper(cfg: ScenarioConfig, info):
    """The harness's wheel mapper for one ``cfg`` (the plant's own construction)."""
    return build_mapper([SimParams.of(cfg)], info)


def const_wheels(cfgs, scenes) -> Array:
    """Constant wheel commands ``(N, W)`` for ``U_CONST``: the robot drives the circle."""
    rows = []
    for c, s in zip(cfgs, scenes, strict=True):
        m = make_mapper(c, s.info)
        w = np.clip(m.sides(np.array([U_CONST])), -m.speed_max, m.speed_max)[0]
        rows.append(w[m.wheel_side])  # each wheel its side's speed, as the mapper does
    return np.array(rows)


class Clock:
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
                "loop_cpu": cend - self.c_setup, "setup_cpu": self.c_setup - self.c0}
