"""ATCR robot asset (``models/atcr.xml``) and its run-time overridable parameters.

The robot is a 4-wheel skid-steer base. Wheel ``i`` is driven by a velocity servo
``tau_i = kv (u_i - qdot_i)`` clipped to ``±wheel_torque_limit`` with ``u_i`` clipped to
``±wheel_speed_limit`` (rad/s). Ideal (no-slip, unicycle) kinematics with track ``b`` and
wheel radius ``r``: ``u_left = (v - ω b/2)/r``, ``u_right = (v + ω b/2)/r``; in MuJoCo the
achieved yaw rate is well below ``ω`` because the wheels must skid sideways to turn
(see /work/shared/notes/mujoco-facts.md, "Skid-steer turning").
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np

MODELS_DIR = Path(__file__).resolve().parents[2] / "models"
ROBOT_XML = MODELS_DIR / "atcr.xml"

WHEELS: tuple[str, ...] = ("fl", "fr", "rl", "rr")
"""Wheel order used everywhere (front-left, front-right, rear-left, rear-right)."""
WHEEL_JOINTS: tuple[str, ...] = tuple(f"wheel_{w}" for w in WHEELS)
WHEEL_GEOMS: tuple[str, ...] = tuple(f"wheel_{w}_geom" for w in WHEELS)
WHEEL_ACTUATORS: tuple[str, ...] = tuple(f"act_{w}" for w in WHEELS)
SENSORS: tuple[str, ...] = (
    "base_pos",
    "base_quat",
    "base_linvel",
    "base_gyro",
    *(f"wheel_{w}_vel" for w in WHEELS),
    *(f"act_{w}_frc" for w in WHEELS),
)


@dataclass
class RobotConfig:
    """Robot parameters applied to the MjSpec before compiling (defaults = atcr.xml)."""

    wheel_friction: float = field(
        default=1.0,
        metadata={
            "help": "tyre sliding friction vs non-floor geoms; tyre-floor contacts use the "
            "floor/patch mu (floor geoms have higher priority), so tune FloorConfig.mu for "
            "traction"
        },
    )
    mass: float = field(
        default=52.0,
        metadata={
            "help": "base body mass [kg] (chassis+battery+mast; 4 x 1.5 kg wheels extra); "
            "inertia is scaled proportionally. Assumption: group robot ~50-60 kg"
        },
    )
    wheel_kv: float = field(
        default=50.0, metadata={"help": "wheel velocity-servo gain kv [N*m/(rad/s)]"}
    )
    wheel_torque_limit: float = field(
        default=20.0, metadata={"help": "wheel motor torque limit [N*m] (assumption)"}
    )
    wheel_speed_limit: float = field(
        default=18.75,
        metadata={"help": "wheel speed command limit [rad/s] (1.5 m/s / 0.08 m, assumption)"},
    )
    wheel_damping: float = field(
        default=0.01, metadata={"help": "wheel bearing viscous damping [N*m*s/rad]"}
    )


def _yaw_quat(yaw: float) -> list[float]:
    return [float(np.cos(yaw / 2)), 0.0, 0.0, float(np.sin(yaw / 2))]


def load_robot_spec(cfg: RobotConfig) -> mujoco.MjSpec:
    """Load ``atcr.xml`` and apply ``cfg`` (mass, friction, servo gains and limits)."""
    if cfg.mass <= 0:
        raise ValueError(f"robot mass must be > 0, got {cfg.mass}")
    if cfg.wheel_torque_limit <= 0 or cfg.wheel_speed_limit <= 0 or cfg.wheel_kv <= 0:
        raise ValueError("wheel_kv, wheel_torque_limit and wheel_speed_limit must be > 0")
    spec = mujoco.MjSpec.from_file(str(ROBOT_XML))
    base = spec.body("base")
    scale = cfg.mass / base.mass
    base.mass = cfg.mass
    base.inertia = np.asarray(base.inertia) * scale
    for g in WHEEL_GEOMS:
        geom = spec.geom(g)
        geom.friction = [cfg.wheel_friction, geom.friction[1], geom.friction[2]]
    for j in WHEEL_JOINTS:
        spec.joint(j).damping = [cfg.wheel_damping, 0.0, 0.0]  # [linear, poly terms]
    for a in WHEEL_ACTUATORS:
        act = spec.actuator(a)
        # <velocity>: gain = kv, bias = -kv * qdot  ->  force = kv (ctrl - qdot)
        act.gainprm[0] = cfg.wheel_kv
        act.biasprm[2] = -cfg.wheel_kv
        act.forcerange = [-cfg.wheel_torque_limit, cfg.wheel_torque_limit]
        act.ctrlrange = [-cfg.wheel_speed_limit, cfg.wheel_speed_limit]
    return spec


def set_robot_pose(spec: mujoco.MjSpec, x: float, y: float, yaw: float) -> None:
    """Place the free base at (x, y, yaw), keeping the XML rest height (wheels on floor)."""
    base = spec.body("base")
    base.pos = [x, y, base.pos[2]]
    base.quat = _yaw_quat(yaw)


def robot_geometry(spec: mujoco.MjSpec) -> dict[str, float]:
    """Wheel radius, half-track (wheel centre to base centre, lateral) and wheelbase [m]."""
    r = float(spec.geom("wheel_fl_geom").size[0])
    fl, rl = spec.body("wheel_fl").pos, spec.body("wheel_rl").pos
    fr = spec.body("wheel_fr").pos
    return {
        "wheel_radius": r,
        "half_track": float(abs(fl[1] - fr[1]) / 2),
        "wheelbase": float(fl[0] - rl[0]),
    }
