"""Couplings of the tow chain (drawbar or rope tendons) and the force on the robot's hitch.

Couplings (``trolley.coupling``).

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

Importing this module does not import ``mujoco``; the functions that edit specs import it.
The force is a numba kernel over the rows (docs/background/method.md, deviation 12).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from atcr_mj.control.compiled import kernel, np_max, np_min, ufunc_of

if TYPE_CHECKING:
    import mujoco

    from atcr_mj.world.scene import SceneInfo
    from atcr_mj.world.trolleys import TrolleyConfig

COUPLINGS: tuple[str, ...] = ("drawbar", "rope")
DRAWBAR_STOP = 0.05  # leg travel [m] either side of the rest length before the end stop


@dataclass(frozen=True)
class HitchModel:
    """Constants that turn the hitch sensors into a force (see :func:`hitch_force`)."""

    coupling: str  # "drawbar", "rope", or "none" without trolleys
    leg_rest: float = 0.0  # drawbar leg rest length [m] (rope: rope length L)
    leg_stiffness: float = 0.0  # per drawbar leg [N/m]
    leg_damping: float = 0.0  # per drawbar leg [N*s/m]
    leg_spread: float = 0.0  # distance between the two leg anchors bar_l, bar_r [m]


def _drawbar_leg(spec, cfg, name, pin, anchor, rest, k, c):
    import mujoco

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


def add_coupling(spec: mujoco.MjSpec, cfg: TrolleyConfig, k: int, pin: str, prefix: str,
                 length: float, spread: float) -> tuple[list[str], list[float], HitchModel]:
    """Couple trolley ``k`` (sites prefixed ``prefix``) to the tow point ``pin`` ahead of it.

    ``length`` is the coupling length, ``spread`` the distance between the trolley's drawbar
    anchors ``bar_l`` / ``bar_r``. Returns the tendon names, their rest lengths (rope: its
    length) and the coupling's :class:`HitchModel` (used for the hitch coupling, ``k = 1``).
    """
    base = "hitch" if k == 1 else f"{'bar' if cfg.coupling == 'drawbar' else 'rope'}_{k - 1}_{k}"
    if cfg.coupling == "drawbar":
        half = spread / 2
        rest = float(np.hypot(length, half))
        cos2 = (length / rest) ** 2
        k_leg = cfg.drawbar_stiffness / (2 * cos2)
        c_leg = cfg.drawbar_damping / (2 * cos2)
        names = [f"{base}_bar_l", f"{base}_bar_r"] if k == 1 else [f"{base}_l", f"{base}_r"]
        for name, side in zip(names, "lr", strict=True):
            _drawbar_leg(spec, cfg, name, pin, f"{prefix}bar_{side}", rest, k_leg, c_leg)
        return names, [rest, rest], HitchModel("drawbar", rest, k_leg, c_leg, spread)
    import mujoco

    name = "hitch_rope" if k == 1 else base
    t = spec.add_tendon(
        name=name,
        limited=mujoco.mjtLimited.mjLIMITED_TRUE,
        range=[0.0, length],
        solref_limit=list(cfg.rope_solref),
        width=0.006,
        rgba=[0.9, 0.8, 0.1, 1.0],
    )
    t.wrap_site(pin)
    t.wrap_site(prefix + "tow_front")
    return [name], [length], HitchModel("rope", length)


def add_hitch_sensors(spec: mujoco.MjSpec, tendons: list[str]) -> tuple[str, ...]:
    """tendonpos, tendonvel, tendonlimitfrc per hitch tendon; names ``{tendon}_{kind}``."""
    import mujoco

    kinds = (
        ("pos", mujoco.mjtSensor.mjSENS_TENDONPOS),
        ("vel", mujoco.mjtSensor.mjSENS_TENDONVEL),
        ("lim", mujoco.mjtSensor.mjSENS_TENDONLIMITFRC),
    )
    names = []
    for t in tendons:
        for kind, typ in kinds:
            name = f"{t}_{kind}"
            spec.add_sensor(name=name, type=typ, objtype=mujoco.mjtObj.mjOBJ_TENDON, objname=t)
            names.append(name)
    return tuple(names)


_F6 = "float64(float64, float64, float64, float64, float64, float64)"


@kernel(inline="always")
def leg_tension_1(length: float, velocity: float, limit_force: float, rest: float,
                  stiffness: float, damping: float) -> float:
    """Tension of one drawbar leg (the scalar kernel of :func:`coupling_tension`)."""
    side = 1.0 if length > rest else -1.0
    return stiffness * (length - rest) + damping * velocity + side * limit_force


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
    return ufunc_of(leg_tension_1, _F6)(length, velocity, limit_force, hitch.leg_rest,
                                        hitch.leg_stiffness, hitch.leg_damping)


_KIND = {"none": 0.0, "rope": 1.0, "drawbar": 2.0}  # HitchGauge's coupling code


class HitchGauge:
    """:func:`hitch_force` of a batch's scenes with their constants resolved once (the
    sensors' columns, each row's :class:`HitchModel` as one float vector): what a plant
    calls per tick.

    ``infos`` is one :class:`SceneInfo` for every row, or one per row: the simulations of a
    batch share the sensor layout (one structure) but not the drawbar's rest length,
    stiffness and damping (``trolley.hitch_length``, ``drawbar_stiffness``,
    ``drawbar_damping`` are per-simulation keys), so row ``i`` reads its own scene's."""

    def __init__(self, infos: SceneInfo | Sequence[SceneInfo]) -> None:
        rows = [infos] if not isinstance(infos, Sequence) else list(infos)
        info = rows[0]
        cols = [info.sensor_adr[name] for name in info.hitch_sensor_names]
        self.cols = np.array(cols, dtype=np.int64).reshape(-1, 3)  # [pos, vel, lim] per leg
        self.k = np.array([[_KIND[r.hitch.coupling], r.hitch.leg_rest, r.hitch.leg_stiffness,
                             r.hitch.leg_damping, r.hitch.leg_spread] for r in rows])

    def __call__(self, sensordata: np.ndarray) -> np.ndarray:
        sd = np.asarray(sensordata, dtype=float)
        sd = sd if sd.ndim == 2 else sd.reshape(1, -1)
        k = self.k if len(self.k) == len(sd) else np.repeat(self.k[:1], len(sd), axis=0)
        return _hitch(sd, self.cols, k)


def hitch_force(sensordata: np.ndarray, info: SceneInfo) -> np.ndarray:
    """Magnitude [N] of the force the chain exerts on the robot at the hitch, per row.

    ``sensordata`` is ``(N, nsensordata)`` (a single ``(nsensordata,)`` row is accepted and
    gives shape ``(1,)``). Only the sensors ``info.hitch_sensor_names`` are read. Rope: the
    rope's limit force. Drawbar: the two legs' tensions ``T_l, T_r`` act along the legs,
    whose angle ``g`` at the pin follows from the triangle (``L_l``, ``L_r``, anchor spread
    ``s``): ``cos g = (L_l^2 + L_r^2 - s^2) / (2 L_l L_r)``, ``|F|^2 = T_l^2 + T_r^2 +
    2 T_l T_r cos g``. Zeros without trolleys. (Per tick: :class:`HitchGauge`.)
    """
    return HitchGauge(info)(sensordata)


@kernel
def _hitch(sd, cols, k):  # noqa: ANN001, ANN202
    """:func:`hitch_force` of every row of ``sd`` (``k`` (N, 5): each row's HitchGauge
    constants)."""
    out = np.zeros(sd.shape[0])
    hitch_rows(sd, cols, k, out)
    return out


@kernel(inline="always")
def hitch_rows(sd, cols, k, out):  # noqa: ANN001, ANN201
    """:func:`_hitch` into ``out`` (N,), which it overwrites (the physics plant's per-tick
    extras call it inside their kernel)."""
    for i in range(sd.shape[0]):
        c = k[i]
        if c[0] == 0.0:  # no trolleys
            out[i] = 0.0
            continue
        if c[0] == 1.0:  # rope: |limit force|
            out[i] = np.abs(sd[i, cols[0, 2]])
            continue
        l1, l2 = sd[i, cols[0, 0]], sd[i, cols[1, 0]]
        t1 = leg_tension_1(l1, sd[i, cols[0, 1]], sd[i, cols[0, 2]], c[1], c[2], c[3])
        t2 = leg_tension_1(l2, sd[i, cols[1, 1]], sd[i, cols[1, 2]], c[1], c[2], c[3])
        cos_g = (l1 * l1 + l2 * l2 - c[4] * c[4]) / (2.0 * l1 * l2)
        cos_g = np_min(np_max(cos_g, -1.0), 1.0)  # np.clip: NaN stays
        f2 = t1 * t1 + t2 * t2 + 2.0 * t1 * t2 * cos_g
        out[i] = np.sqrt(np_max(f2, 0.0))
