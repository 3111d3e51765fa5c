"""Physics world: robot and trolley assets, floor friction layout, scene composition."""

from atcr_mj.world.floor import (
    FloorConfig,
    FloorLayout,
    add_floor,
    floor_friction_at,
)
from atcr_mj.world.robot import RobotConfig, load_robot_spec
from atcr_mj.world.scene import Scene, SceneInfo, build_scene
from atcr_mj.world.trolleys import TrolleyConfig, load_trolley_spec

__all__ = [
    "FloorConfig",
    "FloorLayout",
    "RobotConfig",
    "Scene",
    "SceneInfo",
    "TrolleyConfig",
    "add_floor",
    "build_scene",
    "floor_friction_at",
    "load_robot_spec",
    "load_trolley_spec",
]
