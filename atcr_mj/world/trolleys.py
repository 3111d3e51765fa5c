"""Luggage-trolley asset (``models/trolley.xml``) and the tow chain.

Rolling resistance (Coulomb). Each caster axle gets ``frictionloss = Crr * N_i * r_c``
(no viscous damping by default): a rolling wheel of radius ``r_c`` then carries the
tangential contact force ``F_i = tau / r_c = Crr * N_i``, independent of speed, and a
trolley's drag is ``Crr (m + payload) g``. ``N_i`` is the static normal load of caster
``i``: the trolley spec (payload included) is compiled alone, and its subtree CoM is split
between the front-caster contacts (x = +0.38 m: swivel axis +0.42 m minus the 4 cm trail)
and the rear-wheel contacts (x = -0.42 m) by moment balance, left = right by symmetry (four
supports are statically indeterminate; the symmetric split is what MuJoCo's soft
contacts settle to: within 0.05 % of the contact normal forces at rest, tests/test_trolleys.py).
Empty trolley: front 53.2 %, rear 46.8 % of 196 N (the trailing front contacts are nearer the
CoM); loaded with 46 kg: 52.7 / 47.3 % of 648 N. The axle torque is fixed at the static
load, so a dynamic load transfer (braking pitch, drawbar pull above the axle) does not
shift the rolling resistance: the total stays ``Crr W``. Default Crr 0.02: castor makers
give 1-3 % of the load for rubber / polyurethane treads on hard floors (ISO 2175 /
EN 12527 rolling tests; physics-audit.md item 2). Measured hitch force on a straight tow
with 3 trolleys (Crr 0.02): empty 11.80 N at 0.6 and at 1.0 m/s against 3 Crr m g =
11.77 N; loaded (46 kg each) 38.98 / 38.97 N against 38.85 N (the old viscous model gave
5.9 + 28.4 v N per trolley).

Payload. ``payload`` kg of luggage is added to the frame body as a uniform box 0.75 x 0.50 x
0.60 m (two large suitcases stacked flat, IATA's usual 23 kg checked-bag limit each: 46 kg)
standing centred on the deck, so mass, CoM height, inertia and the caster loads grow.
Default 0: a trolley-collection robot gathers the *empty* trolleys that passengers leave
behind; loaded trolleys are a stress case (set ``payload=46``).

Caster friction. ``caster_friction = 0`` (default) gives the casters priority 0, below the
floor tiles (1): the tile's friction and condim govern, so a wet patch is wet for trolleys
too. ``caster_friction > 0`` keeps that tread mu on every tile (priority 2).

Couplings (``coupling``).

- ``drawbar`` (default): an A-frame drawbar, rigid with the trolley in yaw and pinned (ball
  joint) at the tow point ahead: two 2-site spatial tendons from the pin (robot ``hitch`` or
  trolley k ``tow_rear``) to ``bar_l`` / ``bar_r`` on trolley k+1 (0.4 m apart at its front
  face), each a linear spring-damper with ``springlength`` = its rest length, so it pushes
  as well as pulls. With half-angle ``a`` (``tan a = 0.2 / L``; 33.7 deg for L = 0.3 m) the
  pin has axial stiffness ``2 k cos^2 a`` and lateral ``2 k sin^2 a``; the legs get
  ``k = drawbar_stiffness / (2 cos^2 a)`` and ``c = drawbar_damping / (2 cos^2 a)`` so the
  config keys are the axial values. Hard end stops (tendon limits) at rest length +- 5 cm
  of leg travel catch a ram. This is a trailer: the only yaw freedom is at the pin, and the
  trolley's rigid rear wheels, behind the pin, steer it in line (kinematically stable while
  the pin moves forward, also when the bar is in compression, as long as the rear tyres do
  not skid sideways). A single tendon spring (free pivots at both ends) is a strut that
  buckles under compression. Measured with 6 loaded trolleys (46 kg each) braking from
  1 m/s at 1 m/s^2, with a 20 N zig-zag lateral shove on the trolleys for 0.25 s at the
  brake onset: the single-spring strut let trolley 1 swing 20-22 deg and hit the robot
  (650+ contact steps), the A-frame kept every relative yaw below 0.3 deg with no contact
  and a peak hitch force of 440 N (m a = 396 N; 0.04 deg, 440 N without the shove).
  Springs are passive forces: no constraint rows, so the drawbar costs what a rope does
  (3 trolleys: 23-26 us per step against 25-27 us for the old ropes). Defaults 50 kN/m and
  2000 N*s/m axial are assumptions (a rubber-bushed towing eye; no measurement): the tow
  stretch is < 1 cm up to 500 N, the stiffest chain mode (about 2 sqrt(k/m) = 100 rad/s on
  a 20 kg trolley) takes > 30 steps of 2 ms per period, and the damping is critical for an
  empty trolley (2 sqrt(k m)), 0.55 of critical loaded (a rubber bush alone would give
  about 0.1 of critical; real chains also lose energy in pins and casters). Started at
  1 m/s, 6 loaded trolleys settled from 40 N to 1 N std of hitch force in 3.5 s (400 N*s/m:
  9 N). A fast speed ramp (0.67 m/s^2 with 6 loaded trolleys, about 80 % of the robot's
  traction) still excites +-100 N oscillations: the robot's tyres, not the drawbar.
- ``rope``: one 2-site tendon per coupling with ``limited`` range ``[0, L]``: it pulls only
  when stretched beyond ``L`` (1-3 mm stretch with ``rope_solref``), never pushes; for the
  snatch-load case. A rope-towed chain overruns a robot that decelerates faster than the
  trolleys coast down (``Crr g`` = 0.2 m/s^2 at Crr 0.02).

Hitch force. :func:`hitch_force` is the magnitude of the force the chain exerts on the robot
at its hitch, a pure function of ``sensordata`` rows (sensors ``hitch_sensor_names``:
tendonpos / tendonvel / tendonlimitfrc of the first coupling), usable on ``mujoco.batch``
output.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from atcr_mj.world.robot import MODELS_DIR

if TYPE_CHECKING:
    from atcr_mj.world.scene import SceneInfo

TROLLEY_XML = MODELS_DIR / "trolley.xml"
CASTERS: tuple[str, ...] = ("fl", "fr", "rl", "rr")
GRAVITY = 9.81
MAX_TROLLEYS = 10
COUPLINGS: tuple[str, ...] = ("drawbar", "rope")
DRAWBAR_STOP = 0.05  # leg travel [m] either side of the rest length before the end stop
CASTER_PRIORITY_FLOOR = 0  # below the floor tiles (1): the tile's friction governs
CASTER_PRIORITY_OWN = 2  # above the floor tiles: the caster's own friction governs
PAYLOAD_BOX = (0.75, 0.50, 0.60)  # luggage box on the deck, full sizes x, y, z [m]


@dataclass
class TrolleyConfig:
    """Trolley and coupling parameters applied to the MjSpec before compiling."""

    mass: float = field(
        default=20.0,
        metadata={"help": "total empty trolley mass [kg] (assumption: typical 15-30 kg)"},
    )
    payload: float = field(
        default=0.0,
        metadata={
            "help": "luggage on the deck [kg], a 0.75x0.5x0.6 m box centred on the deck "
            "(adds mass, CoM height, inertia, caster load). Default 0: a collection robot "
            "tows empty trolleys; loaded stress case e.g. 46 = 2 x 23 kg (IATA checked-bag "
            "limit)"
        },
    )
    tether_length: float = field(
        default=0.3,
        metadata={
            "help": "coupling length [m] from trolley k tow_rear to trolley k+1's front "
            "(rope length, or drawbar pin-to-front-face length; assumption)"
        },
    )
    hitch_length: float = field(
        default=0.3,
        metadata={"help": "coupling length [m] from the robot hitch to trolley 1's front "
                          "(assumption)"},
    )
    coupling: str = field(
        default="drawbar",
        metadata={
            "help": "drawbar = A-frame spring drawbar pinned at the tow point (pulls and "
            "pushes); rope = slack tether that only pulls (snatch loads)"
        },
    )
    drawbar_stiffness: float = field(
        default=5.0e4,
        metadata={
            "help": "drawbar axial stiffness [N/m] (assumption: rubber-bushed towing eye; "
            "< 1 cm stretch at 500 N)"
        },
    )
    drawbar_damping: float = field(
        default=2000.0,
        metadata={
            "help": "drawbar axial damping [N*s/m] (assumption: critical for an empty "
            "20 kg trolley on the default stiffness, 2*sqrt(k*m))"
        },
    )
    rolling_resistance: float = field(
        default=0.02,
        metadata={
            "help": "Coulomb rolling-resistance coefficient Crr; axle frictionloss = "
            "Crr*N_i*r_caster with N_i the static load of caster i (castor rolling "
            "resistance 1-3 % of load on hard floors: castor makers' ISO 2175 / "
            "EN 12527 data)"
        },
    )
    caster_damping: float = field(
        default=0.0,
        metadata={
            "help": "viscous caster-axle damping [N*m*s/rad]; 0 = none (rolling resistance "
            "is Coulomb); > 0 only as an explicit assumption (e.g. dragging brakes)"
        },
    )
    caster_friction: float = field(
        default=0.0,
        metadata={
            "help": "caster tread sliding friction; 0 = use the floor tile's friction (a wet "
            "patch is wet for trolleys too); > 0 = keep this mu on every tile"
        },
    )
    swivel_damping: float = field(
        default=0.05, metadata={"help": "front caster swivel-hinge damping [N*m*s/rad] "
                                 "(assumption: damps caster shimmy)"}
    )
    rope_solref: tuple[float, ...] = field(
        default=(0.02, 1.0),
        metadata={
            "help": "solref (timeconst [s], dampratio) of the rope limits and the drawbar "
            "end stops (assumption: MuJoCo's default constraint softness)"
        },
    )


@dataclass(frozen=True)
class HitchModel:
    """Constants that turn the hitch sensors into a force (see :func:`hitch_force`)."""

    coupling: str  # "drawbar", "rope", or "none" without trolleys
    leg_rest: float = 0.0  # drawbar leg rest length [m] (rope: rope length L)
    leg_stiffness: float = 0.0  # per drawbar leg [N/m]
    leg_damping: float = 0.0  # per drawbar leg [N*s/m]
    leg_spread: float = 0.0  # distance between the two leg anchors bar_l, bar_r [m]


def _payload_inertial(spec: mujoco.MjSpec, payload: float) -> None:
    """Merge the payload box into the frame's explicit inertial (parallel-axis theorem).

    The visual box geom is added for any payload (transparent at 0 kg), so models with
    different payloads have the same structure (one batch may mix them).
    """
    frame = spec.body("frame")
    deck = spec.geom("deck")
    lx, ly, lz = PAYLOAD_BOX
    p_pos = np.array([float(deck.pos[0]), 0.0, float(deck.pos[2] + deck.size[2]) + lz / 2])
    p_inertia = payload / 12 * np.array([ly**2 + lz**2, lx**2 + lz**2, lx**2 + ly**2])
    m0, c0 = float(frame.mass), np.asarray(frame.ipos, dtype=float)
    m = m0 + payload
    com = (m0 * c0 + payload * p_pos) / m
    inertia = np.asarray(frame.inertia, dtype=float) + p_inertia
    for mi, ci in ((m0, c0), (payload, p_pos)):
        d = ci - com  # offsets lie on the z axis (x = y = 0): the sum stays diagonal
        inertia = inertia + mi * np.array([d[1] ** 2 + d[2] ** 2, d[0] ** 2 + d[2] ** 2,
                                           d[0] ** 2 + d[1] ** 2])
    frame.mass, frame.ipos, frame.inertia = m, com, inertia
    frame.add_geom(
        name="payload", type=mujoco.mjtGeom.mjGEOM_BOX, size=[lx / 2, ly / 2, lz / 2],
        pos=p_pos, contype=0, conaffinity=0, group=1, mass=0.0,
        rgba=[0.45, 0.3, 0.2, 1.0 if payload > 0 else 0.0],
    )


def static_caster_loads(spec: mujoco.MjSpec) -> dict[str, float]:
    """Static normal load [N] per caster of a lone trolley at rest (order ``CASTERS``).

    Compiles a copy of ``spec`` and splits the subtree weight between the front-caster and
    rear-wheel contact lines (x of each wheel centre) by moment balance, left = right.
    """
    model = spec.copy().compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    frame = model.body("frame").id
    weight = float(model.body_subtreemass[frame]) * GRAVITY
    xc = float(data.subtree_com[frame][0])
    x = {c: float(data.xpos[model.body(f"caster_{c}").id][0]) for c in CASTERS}
    xf, xr = (x["fl"] + x["fr"]) / 2, (x["rl"] + x["rr"]) / 2
    front = weight * (xc - xr) / (xf - xr) / 2
    rear = weight * (xf - xc) / (xf - xr) / 2
    return {"fl": front, "fr": front, "rl": rear, "rr": rear}


def load_trolley_spec(cfg: TrolleyConfig) -> mujoco.MjSpec:
    """Load ``trolley.xml`` and apply mass, payload, rolling resistance, friction, damping.

    ``cfg.mass`` is the empty total; the frame body gets ``mass - (wheels + forks)`` and its
    inertia is scaled by the same ratio, then ``cfg.payload`` is merged into it.
    """
    spec = mujoco.MjSpec.from_file(str(TROLLEY_XML))
    frame = spec.body("frame")
    parts = sum(float(g.mass) for b in spec.bodies if b.name != "frame" for g in b.geoms)
    frame_mass = cfg.mass - parts
    if frame_mass <= 0.5:
        raise ValueError(f"trolley mass must exceed {parts + 0.5:.1f} kg, got {cfg.mass}")
    if cfg.payload < 0:
        raise ValueError(f"trolley payload must be >= 0, got {cfg.payload}")
    frame.inertia = np.asarray(frame.inertia) * (frame_mass / frame.mass)
    frame.mass = frame_mass
    _payload_inertial(spec, cfg.payload)
    r_c = float(spec.geom("caster_fl_geom").size[0])
    loads = static_caster_loads(spec)
    own = cfg.caster_friction > 0
    for c in CASTERS:
        j = spec.joint(f"caster_{c}")
        j.damping = [cfg.caster_damping, 0.0, 0.0]  # MuJoCo 4: [linear, poly terms]
        j.frictionloss = cfg.rolling_resistance * loads[c] * r_c
        g = spec.geom(f"caster_{c}_geom")
        g.priority = CASTER_PRIORITY_OWN if own else CASTER_PRIORITY_FLOOR
        if own:
            g.friction = [cfg.caster_friction, g.friction[1], g.friction[2]]
    for s in ("fl", "fr"):
        spec.joint(f"swivel_{s}").damping = [cfg.swivel_damping, 0.0, 0.0]
    return spec


def check_n_trolleys(n: int) -> None:
    """Raise ``ValueError`` unless ``0 <= n <= 10``."""
    if isinstance(n, bool) or int(n) != n or not 0 <= n <= MAX_TROLLEYS:
        raise ValueError(f"trolleys must be in [0, {MAX_TROLLEYS}], got {n}")


@dataclass(frozen=True)
class ChainLayout:
    """What :func:`add_trolley_chain` added (names; tendons grouped by coupling)."""

    bodies: tuple[str, ...]  # trolley frame bodies, 1 = next to the robot
    tendons: tuple[str, ...]  # all coupling tendons, hitch coupling first
    rest_lengths: tuple[float, ...]  # per tendon: rope length L or drawbar leg rest length
    hitch_sensors: tuple[str, ...]
    hitch: HitchModel


def _drawbar_leg(spec, cfg, name, pin, anchor, rest, k, c):
    t = spec.add_tendon(
        name=name,
        limited=mujoco.mjtLimited.mjLIMITED_TRUE,
        range=[rest - DRAWBAR_STOP, rest + DRAWBAR_STOP],
        solref_limit=list(cfg.rope_solref),
        stiffness=[k, 0.0, 0.0],
        damping=[c, 0.0, 0.0],
        springlength=[rest, rest],
        width=0.008,
        rgba=[0.6, 0.6, 0.65, 1.0],
    )
    t.wrap_site(pin)
    t.wrap_site(anchor)
    return t


def add_trolley_chain(
    spec: mujoco.MjSpec,
    cfg: TrolleyConfig,
    n: int,
    robot_pose: tuple[float, float, float],
    hitch_x: float,
    slack: float = 0.005,
) -> ChainLayout:
    """Attach ``n`` trolleys in a straight line behind the robot and couple them.

    Trolleys are placed along ``-x`` of the robot heading: ropes ``slack`` m shorter than
    their length (no initial tension), drawbars at their rest length (no initial force).
    ``hitch_x`` is the hitch's x in the robot frame. Adds the hitch sensors.
    """
    check_n_trolleys(n)
    if cfg.coupling not in COUPLINGS:
        raise ValueError(f"unknown coupling {cfg.coupling!r}; allowed: {', '.join(COUPLINGS)}")
    drawbar = cfg.coupling == "drawbar"
    x0, y0, yaw = robot_pose
    heading = np.array([np.cos(yaw), np.sin(yaw)])
    quat = [float(np.cos(yaw / 2)), 0.0, 0.0, float(np.sin(yaw / 2))]
    bodies: list[str] = []
    tendons: list[str] = []
    rests: list[float] = []
    hitch = HitchModel("none")
    s = hitch_x  # along-heading coordinate of the previous tow point
    prev_site, length = "hitch", cfg.hitch_length
    for k in range(1, n + 1):
        child = load_trolley_spec(cfg)
        fx = float(child.site("tow_front").pos[0])
        rx = float(child.site("tow_rear").pos[0])
        pl, pr = (np.asarray(child.site(f"bar_{side}").pos, dtype=float) for side in "lr")
        centre = s - length - fx if drawbar else s - (length - slack) - fx
        xy = np.array([x0, y0]) + centre * heading
        frame = spec.worldbody.add_frame(pos=[xy[0], xy[1], 0.0], quat=quat)
        prefix = f"trolley{k}_"
        spec.attach(child, prefix=prefix, frame=frame)
        bodies.append(prefix + "frame")
        base = "hitch" if k == 1 else f"{'bar' if drawbar else 'rope'}_{k - 1}_{k}"
        if drawbar:
            spread = float(np.linalg.norm(pl - pr))
            half = spread / 2
            rest = float(np.hypot(length, half))
            cos2 = (length / rest) ** 2
            k_leg = cfg.drawbar_stiffness / (2 * cos2)
            c_leg = cfg.drawbar_damping / (2 * cos2)
            names = (f"{base}_bar_l", f"{base}_bar_r") if k == 1 else (f"{base}_l", f"{base}_r")
            for name, side in zip(names, "lr", strict=True):
                _drawbar_leg(spec, cfg, name, prev_site, f"{prefix}bar_{side}", rest, k_leg,
                             c_leg)
                tendons.append(name)
                rests.append(rest)
            if k == 1:
                hitch = HitchModel("drawbar", rest, k_leg, c_leg, spread)
        else:
            name = "hitch_rope" if k == 1 else base
            t = spec.add_tendon(
                name=name,
                limited=mujoco.mjtLimited.mjLIMITED_TRUE,
                range=[0.0, length],
                solref_limit=list(cfg.rope_solref),
                width=0.006,
                rgba=[0.9, 0.8, 0.1, 1.0],
            )
            t.wrap_site(prev_site)
            t.wrap_site(prefix + "tow_front")
            tendons.append(name)
            rests.append(length)
            if k == 1:
                hitch = HitchModel("rope", length)
        s = centre + rx
        prev_site, length = prefix + "tow_rear", cfg.tether_length
    sensors = _add_hitch_sensors(spec, tendons[:2] if drawbar else tendons[:1])
    return ChainLayout(tuple(bodies), tuple(tendons), tuple(rests), sensors, hitch)


SENSOR_KINDS = (
    ("pos", mujoco.mjtSensor.mjSENS_TENDONPOS),
    ("vel", mujoco.mjtSensor.mjSENS_TENDONVEL),
    ("lim", mujoco.mjtSensor.mjSENS_TENDONLIMITFRC),
)


def _add_hitch_sensors(spec: mujoco.MjSpec, tendons: list[str]) -> tuple[str, ...]:
    """tendonpos, tendonvel, tendonlimitfrc per hitch tendon; names ``{tendon}_{kind}``."""
    names = []
    for t in tendons:
        for kind, typ in SENSOR_KINDS:
            name = f"{t}_{kind}"
            spec.add_sensor(name=name, type=typ, objtype=mujoco.mjtObj.mjOBJ_TENDON, objname=t)
            names.append(name)
    return tuple(names)


def coupling_tension(
    length: np.ndarray, velocity: np.ndarray, limit_force: np.ndarray, hitch: HitchModel
) -> np.ndarray:
    """Tension [N] of a coupling tendon (> 0 pulls the ends together, < 0 pushes apart).

    Drawbar leg: spring ``k (L - L0)`` + damper ``c dL/dt`` + end-stop force (MuJoCo's
    ``tendonlimitfrc`` is >= 0 on either stop: it pulls beyond the upper stop and pushes
    below the lower one). Rope: the limit force (the rope has no spring).
    """
    if hitch.coupling == "rope":
        return np.asarray(limit_force, dtype=float)
    side = np.where(length > hitch.leg_rest, 1.0, -1.0)
    return (hitch.leg_stiffness * (length - hitch.leg_rest) + hitch.leg_damping * velocity
            + side * limit_force)


def hitch_force(sensordata: np.ndarray, info: SceneInfo) -> np.ndarray:
    """Magnitude [N] of the force the chain exerts on the robot at the hitch, per row.

    ``sensordata`` is ``(N, nsensordata)`` (a single ``(nsensordata,)`` row is accepted and
    gives shape ``(1,)``). Only the sensors ``info.hitch_sensor_names`` are read. Rope: the
    rope's limit force. Drawbar: the two legs' tensions ``T_l, T_r`` act along the legs,
    whose angle ``g`` at the pin follows from the triangle (``L_l``, ``L_r``, anchor spread
    ``s``): ``cos g = (L_l^2 + L_r^2 - s^2) / (2 L_l L_r)``, ``|F|^2 = T_l^2 + T_r^2 +
    2 T_l T_r cos g``. Zeros without trolleys.
    """
    sd = np.atleast_2d(np.asarray(sensordata, dtype=float))
    hitch = info.hitch
    if hitch.coupling == "none":
        return np.zeros(sd.shape[0])

    def col(name: str) -> np.ndarray:
        return sd[:, info.sensor_adr[name]]

    names = info.hitch_sensor_names
    legs = [names[i : i + 3] for i in range(0, len(names), 3)]
    tension, length = [], []
    for pos, vel, lim in legs:
        length.append(col(pos))
        tension.append(coupling_tension(col(pos), col(vel), col(lim), hitch))
    if hitch.coupling == "rope":
        return np.abs(tension[0])
    (t1, t2), (l1, l2) = tension, length
    cos_g = np.clip((l1**2 + l2**2 - hitch.leg_spread**2) / (2 * l1 * l2), -1.0, 1.0)
    return np.sqrt(np.maximum(t1**2 + t2**2 + 2 * t1 * t2 * cos_g, 0.0))
