"""What the physics plant needs of one simulation, and the wheel mapper built from it.

>>> from atcr_mj import scenarios
>>> from atcr_mj.engines.params import SimParams
>>> p = SimParams.of(scenarios.get("tow_circle"))   # world and drive, no controller gains
>>> p.trolleys, p.h
(3, 0.01)

The plant is given a list of :class:`SimParams`, never a whole scenario config: the robot,
trolley and floor parameters, the chain length, the mapper settings and the control period.
:func:`build_mapper` is the one construction of the wheel mapper for ``N`` simulations, used
by the plant and by the benchmark's naive loop alike: ``χ`` from the calibration at the
*configured* floor friction ``mapper.mu`` (never the true floor) and the towed trolley
count, unless ``mapper.track_factor`` fixes it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..control.mapper import MapperConfig, WheelMapper, chi_of_mu
from ..world.floor import FloorConfig
from ..world.robot import RobotConfig
from ..world.trolleys import TrolleyConfig


@dataclass(frozen=True)
class SimParams:
    """World and drive parameters of one physics simulation."""

    robot: RobotConfig
    trolley: TrolleyConfig
    floor: FloorConfig
    trolleys: int
    mapper: MapperConfig
    h: float
    parked: tuple[float, float, float] | None = None  # a trolley to collect (dock.enabled)

    @classmethod
    def of(cls, cfg: Any) -> SimParams:
        """The parameters of a :class:`~atcr_mj.config.ScenarioConfig` (read, not kept)."""
        parked = None
        if cfg.dock.enabled:  # the seeded pose of the trolley the cycle collects
            from ..collect.plan import parked_tuple

            parked = parked_tuple(cfg.dock, cfg.seed)
        return cls(cfg.robot, cfg.trolley, cfg.floor, cfg.trolleys, cfg.mapper, cfg.h, parked)


def check_batchable(params: list[SimParams]) -> None:
    """Simulations of one batch share the robot, the model structure, the control period and
    limits."""
    from ..world.robot_spec import read_robot_spec

    first = params[0]
    robot = read_robot_spec(first.robot.spec).identity
    for c in params[1:]:
        if read_robot_spec(c.robot.spec).identity != robot:
            raise ValueError("simulations of one batch must share one robot spec "
                             f"(robot.spec {first.robot.spec!r} and {c.robot.spec!r})")
        if c.trolleys != first.trolleys or len(c.floor.patches) != len(first.floor.patches):
            raise ValueError("simulations of one batch must share trolleys and floor patches")
        if c.h != first.h or c.robot.wheel_speed_limit != first.robot.wheel_speed_limit:
            raise ValueError("simulations of one batch must share control_dt and robot limits")
        if (c.mapper.wheel_accel_max, c.mapper.wheel_speed_max) != (
                first.mapper.wheel_accel_max, first.mapper.wheel_speed_max):
            raise ValueError("simulations of one batch must share mapper limits")


def track_factor(mapper: MapperConfig, calibration: dict | None, trolleys: int) -> float:
    """The mapper's ``χ``: ``mapper.track_factor`` if set, else the calibration's at the
    configured friction ``mapper.mu`` and ``trolleys`` towed."""
    if mapper.track_factor > 0:
        return mapper.track_factor
    return float(chi_of_mu(mapper.mu, calibration, trolleys))


def build_mapper(params: list[SimParams], info: Any, calibration: dict | None = None
                 ) -> WheelMapper:
    """The wheel mapper of ``N`` simulations of one scene structure (``info``: SceneInfo),
    reset; ``calibration`` defaults to the robot spec's (the shipped one for the ATCR; none,
    i.e. ``χ = 1``, for a spec without one). The wheel speed limit is ``mapper.wheel_speed_max``
    or else the robot's (``info.wheel_speed_limit``)."""
    p0 = params[0]
    if calibration is None:
        from ..world.robot_spec import read_robot_spec

        calibration = read_robot_spec(p0.robot.spec).load_calibration()
    chi = np.array([track_factor(p.mapper, calibration, p.trolleys) for p in params])
    mapper = WheelMapper(info.wheel_radius, info.track, chi,
                         p0.mapper.wheel_speed_max or info.wheel_speed_limit,
                         p0.mapper.wheel_accel_max, p0.h, info.wheel_sides)
    mapper.reset(len(params))
    return mapper
