"""Physics world: robot spec and assets, trolleys, floor friction layout, scene composition.

The names below are imported on first use (PEP 562), so that importing a submodule for its
config dataclass (``atcr_mj.world.robot``, ``.trolleys``, ``.floor``) does not import
``mujoco`` through :mod:`atcr_mj.world.scene`.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from atcr_mj.world.floor import FloorConfig, FloorLayout, add_floor, floor_friction_at
    from atcr_mj.world.robot import RobotConfig, load_robot, load_robot_spec
    from atcr_mj.world.robot_spec import RobotSpec, read_robot_spec
    from atcr_mj.world.scene import Scene, SceneInfo, build_scene
    from atcr_mj.world.trolleys import TrolleyConfig, load_trolley_spec

_HOME = {
    "FloorConfig": "floor",
    "FloorLayout": "floor",
    "add_floor": "floor",
    "floor_friction_at": "floor",
    "RobotConfig": "robot",
    "load_robot": "robot",
    "load_robot_spec": "robot",
    "RobotSpec": "robot_spec",
    "read_robot_spec": "robot_spec",
    "Scene": "scene",
    "SceneInfo": "scene",
    "build_scene": "scene",
    "TrolleyConfig": "trolleys",
    "load_trolley_spec": "trolleys",
}

__all__ = [
    "FloorConfig",
    "FloorLayout",
    "RobotConfig",
    "RobotSpec",
    "Scene",
    "SceneInfo",
    "TrolleyConfig",
    "add_floor",
    "build_scene",
    "floor_friction_at",
    "load_robot",
    "load_robot_spec",
    "load_trolley_spec",
    "read_robot_spec",
]


def __getattr__(name: str) -> Any:
    if name not in _HOME:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{_HOME[name]}"), name)
    globals()[name] = value
    return value
