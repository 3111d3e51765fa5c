"""A parked trolley to collect, and the latch that couples it to the docking arm's hitch.

The parked trolley is the shipped ``trolley.xml`` (the chain's trolley, with its mass,
casters and rolling resistance from ``trolley.*``) on its own free joint, attached with the
prefix ``parked_``; it is not coupled to anything until the latch closes.

The latch is a ``connect`` equality between the arm's hitch pin (site ``arm_hitch``) and the
trolley's tow point (site ``parked_tow_front``), created inactive and switched with
``MjData.eq_active`` by the collection cycle. A ``connect`` is a ball pin: the towed trolley
is free in yaw about its tow point, and its rigid rear wheels steer it in line behind the
pin, as in the drawbar coupling (:mod:`atcr_mj.world.couplings`), whose A-frame bar here is
the arm itself. The pin's compliance is MuJoCo's default constraint softness (solref
0.02 s, damping ratio 1): an assumption, not the drawbar's 50 kN/m bushing.
"""

from __future__ import annotations

import mujoco

from ..control.kinematics import yaw_quat
from .trolleys import TOW_FRONT, TrolleyConfig, load_trolley_spec, take_options

PREFIX = "parked_"
LATCH = "latch"
TOW_SITE = PREFIX + TOW_FRONT


def add_parked_trolley(spec: mujoco.MjSpec, cfg: TrolleyConfig,
                       pose: tuple[float, float, float]) -> str:
    """Attach a free trolley with its frame at ``pose`` = (x, y, yaw); returns its frame
    body's name."""
    x, y, yaw = (float(v) for v in pose)
    child = load_trolley_spec(cfg)
    take_options(child, spec)
    frame = spec.worldbody.add_frame(pos=[x, y, 0.0], quat=yaw_quat(yaw))
    spec.attach(child, prefix=PREFIX, frame=frame)
    return PREFIX + "frame"


def add_latch(spec: mujoco.MjSpec, hitch_site: str = "arm_hitch") -> str:
    """The inactive ``connect`` latch between ``hitch_site`` and the parked tow point."""
    eq = spec.add_equality(name=LATCH, type=mujoco.mjtEq.mjEQ_CONNECT,
                           objtype=mujoco.mjtObj.mjOBJ_SITE, name1=hitch_site, name2=TOW_SITE)
    eq.active = False
    return LATCH
