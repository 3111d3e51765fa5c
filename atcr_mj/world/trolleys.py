"""Luggage-trolley asset (``models/trolley.xml``) and the tow chain.

Chain topology: robot ``hitch`` --rope(hitch_length)--> trolley 1 ``tow_front``;
trolley k ``tow_rear`` --rope(tether_length)--> trolley k+1 ``tow_front``. Each rope is a
2-site spatial tendon with ``limited`` range ``[0, L]``: the limit constraint only acts when
the rope is stretched beyond ``L`` (pull, never push), which is the measured behaviour in
mujoco-facts.md (1-3 mm stretch, 11-20x real time for 3 trolleys). A tendon hitch was
chosen over ``equality/connect`` because it is ~2-3x cheaper and behaves like the soft
tow-rope abstraction; use an equality if a rigid latch is needed.

Rolling resistance. With slack ropes nothing stops a trolley but its own casters, and
frictionless trolleys overrun the robot (facts). Each caster axle gets
``frictionloss = Crr * m g / 4 * r_c`` (Coulomb rolling resistance, deceleration
``Crr g``) plus viscous ``damping = c`` (deceleration ``4 c v / (m r_c^2)``). Defaults
(Crr 0.03, c 0.04) give a = 0.29 + 1.42 v m/s² on an empty 20 kg trolley: a trolley coasting
from 0.5 m/s stops in ``v0/k - a0/k² ln(1 + k v0/a0)`` ≈ 0.17 m (measured 0.16 m), less than
the 0.3 m rope slack, so the chain does not collide when the robot stops hard from 0.5 m/s
(it would from ≳0.8 m/s: ramp the speed down). Towing drag ≈ 6 + 28 v N per trolley
(≈ 200 N for 10 trolleys at 0.5 m/s vs ≈ 455 N robot traction at mu 0.8). This is a
deliberately lossy trolley (assumption: brake drag/worn casters; Crr 0.03 is at the top of
the 0.01-0.03 range for castors, the viscous term is a stand-in for the trolleys' deadman
brakes). With Crr 0.02 and no damping the measured chain collided.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np

from atcr_mj.world.robot import MODELS_DIR

TROLLEY_XML = MODELS_DIR / "trolley.xml"
CASTERS: tuple[str, ...] = ("fl", "fr", "rl", "rr")
GRAVITY = 9.81
MAX_TROLLEYS = 10


@dataclass
class TrolleyConfig:
    """Trolley and tow-rope parameters applied to the MjSpec before compiling."""

    mass: float = field(
        default=20.0,
        metadata={"help": "total empty trolley mass [kg] (assumption: typical 15-30 kg)"},
    )
    tether_length: float = field(
        default=0.3,
        metadata={"help": "rope length [m] between trolley k tow_rear and k+1 tow_front"},
    )
    hitch_length: float = field(
        default=0.3,
        metadata={"help": "rope length [m] from the robot hitch to trolley 1 tow_front"},
    )
    rolling_resistance: float = field(
        default=0.03,
        metadata={
            "help": "Coulomb rolling-resistance coefficient Crr (axle frictionloss = "
            "Crr*m*g/4*r_caster)"
        },
    )
    caster_damping: float = field(
        default=0.04,
        metadata={"help": "viscous caster-axle damping [N*m*s/rad] (rolling resistance)"},
    )
    caster_friction: float = field(
        default=0.5,
        metadata={"help": "caster tread sliding friction (kept on all floor tiles)"},
    )
    swivel_damping: float = field(
        default=0.05, metadata={"help": "front caster swivel-hinge damping [N*m*s/rad]"}
    )
    rope_solref: tuple[float, ...] = field(
        default=(0.02, 1.0),
        metadata={"help": "rope limit solref (timeconst [s], dampratio)"},
    )


def load_trolley_spec(cfg: TrolleyConfig) -> mujoco.MjSpec:
    """Load ``trolley.xml`` and apply mass, rolling resistance, friction and swivel damping.

    ``cfg.mass`` is the total; the frame body gets ``mass - (wheels + forks)`` and its
    inertia is scaled by the same ratio.
    """
    spec = mujoco.MjSpec.from_file(str(TROLLEY_XML))
    frame = spec.body("frame")
    parts = sum(float(g.mass) for b in spec.bodies if b.name != "frame" for g in b.geoms)
    frame_mass = cfg.mass - parts
    if frame_mass <= 0.5:
        raise ValueError(f"trolley mass must exceed {parts + 0.5:.1f} kg, got {cfg.mass}")
    frame.inertia = np.asarray(frame.inertia) * (frame_mass / frame.mass)
    frame.mass = frame_mass
    r_c = float(spec.geom("caster_fl_geom").size[0])
    for c in CASTERS:
        j = spec.joint(f"caster_{c}")
        j.damping = [cfg.caster_damping, 0.0, 0.0]  # MuJoCo 4: [linear, poly terms]
        j.frictionloss = cfg.rolling_resistance * cfg.mass * GRAVITY / 4 * r_c
        g = spec.geom(f"caster_{c}_geom")
        g.friction = [cfg.caster_friction, g.friction[1], g.friction[2]]
    for s in ("fl", "fr"):
        spec.joint(f"swivel_{s}").damping = [cfg.swivel_damping, 0.0, 0.0]
    return spec


def check_n_trolleys(n: int) -> None:
    """Raise ``ValueError`` unless ``0 <= n <= 10``."""
    if isinstance(n, bool) or int(n) != n or not 0 <= n <= MAX_TROLLEYS:
        raise ValueError(f"trolleys must be in [0, {MAX_TROLLEYS}], got {n}")


def add_trolley_chain(
    spec: mujoco.MjSpec,
    cfg: TrolleyConfig,
    n: int,
    robot_pose: tuple[float, float, float],
    hitch_x: float,
    slack: float = 0.005,
) -> tuple[list[str], list[str]]:
    """Attach ``n`` trolleys in a straight line behind the robot and rope them together.

    Trolleys are placed along ``-x`` of the robot heading with every rope ``slack`` m
    shorter than its length (no initial tension). ``hitch_x`` is the hitch's x in the
    robot frame. Returns (trolley frame body names, tendon names; hitch rope first).
    """
    check_n_trolleys(n)
    x0, y0, yaw = robot_pose
    heading = np.array([np.cos(yaw), np.sin(yaw)])
    quat = [float(np.cos(yaw / 2)), 0.0, 0.0, float(np.sin(yaw / 2))]
    bodies: list[str] = []
    tendons: list[str] = []
    s = hitch_x  # along-heading coordinate of the previous tow point
    prev_site, rope = "hitch", cfg.hitch_length
    for k in range(1, n + 1):
        child = load_trolley_spec(cfg)
        fx = float(child.site("tow_front").pos[0])
        rx = float(child.site("tow_rear").pos[0])
        centre = s - (rope - slack) - fx
        xy = np.array([x0, y0]) + centre * heading
        frame = spec.worldbody.add_frame(pos=[xy[0], xy[1], 0.0], quat=quat)
        prefix = f"trolley{k}_"
        spec.attach(child, prefix=prefix, frame=frame)
        bodies.append(prefix + "frame")
        name = "hitch_rope" if k == 1 else f"rope_{k - 1}_{k}"
        t = spec.add_tendon(
            name=name,
            limited=mujoco.mjtLimited.mjLIMITED_TRUE,
            range=[0.0, rope],
            solref_limit=list(cfg.rope_solref),
            width=0.006,
            rgba=[0.9, 0.8, 0.1, 1.0],
        )
        t.wrap_site(prev_site)
        t.wrap_site(prefix + "tow_front")
        tendons.append(name)
        s = centre + rx
        prev_site, rope = prefix + "tow_rear", cfg.tether_length
    return bodies, tendons
