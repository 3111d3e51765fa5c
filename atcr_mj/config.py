"""Scenario configuration: typed dataclasses, ``--set`` overrides and ``--help-config``.

A scenario is one :class:`ScenarioConfig` tree. Every leaf is a dataclass field with a
type annotation (``float``, ``int``, ``bool``, ``str``, ``tuple[float, ...]`` or
``list[list[float]]``) and a ``metadata["help"]`` string. ``--set key=value`` addresses a
leaf by its dotted path (``funnel.rho_inf=[0.02,0.02,0.05]``, ``duration=20``) and coerces
the text by the annotation: numbers as numbers, booleans as ``true``/``false``, sequences as
JSON lists or comma-separated numbers.
"""

from __future__ import annotations

import dataclasses
import difflib
import functools
import json
import math
import types
import typing
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .control.asmdob import ASMDOBConfig
from .control.baselines import PIDConfig, SMCConfig
from .control.disturbance import DisturbanceConfig
from .control.eso import ESOConfig
from .control.funnel import FunnelConfig
from .control.mapper import MapperConfig
from .control.ppc import PPCConfig
from .errors import ConfigError
from .render.video import VideoConfig
from .sensing import SensingConfig
from .world.floor import FloorConfig
from .world.robot import RobotConfig
from .world.trolleys import TrolleyConfig

ENGINES = ("kinematic", "mujoco", "batch")
CONTROLLERS = ("ppc", "smc", "pid")
OBSERVERS = ("asmdob", "eso", "none")
REFERENCES = ("circle", "lemniscate", "waypoints")
DEFAULT_CONTROL_DT = {"kinematic": 1e-3, "mujoco": 1e-2, "batch": 1e-2}


@dataclass
class InitialConfig:
    x: float = field(default=1.3, metadata={"help": "initial x (m)"})
    y: float = field(default=1.2, metadata={"help": "initial y (m)"})
    theta: float = field(
        default=math.nan,
        metadata={"help": "initial heading (rad); nan = aligned with the first command phi(0)"},
    )


@dataclass
class ReferenceConfig:
    kind: str = field(default="circle", metadata={"help": "circle | lemniscate | waypoints"})
    radius: float = field(default=1.0, metadata={"help": "circle radius (m)"})
    speed: float = field(default=1.0, metadata={"help": "path speed (m/s)"})
    center: tuple[float, float] = field(default=(0.0, 0.0), metadata={"help": "centre (m)"})
    phase: float = field(default=0.0, metadata={"help": "phase at t = 0 (rad)"})
    size: float = field(default=2.0, metadata={"help": "lemniscate half-width a (m)"})
    waypoints: list[list[float]] = field(
        default_factory=list, metadata={"help": "waypoint path: [[x, y], ...] (m)"}
    )
    ramp: float = field(
        default=0.0, metadata={"help": "circle/lemniscate: seconds to ramp up from rest (0 = none)"}
    )
    accel: float = field(default=0.5, metadata={"help": "waypoint speed profile accel (m/s^2)"})
    lat_accel: float = field(
        default=0.0, metadata={"help": "waypoint lateral accel limit in curves (0 = none)"}
    )


@dataclass
class LimitsConfig:
    """Input saturation of the kinematic engine (the physics engine uses the mapper's)."""

    v_max: float = field(default=math.inf, metadata={"help": "|v| limit (m/s), inf = none"})
    w_max: float = field(default=math.inf, metadata={"help": "|omega| limit (rad/s), inf = none"})


@dataclass
class ScenarioConfig:
    name: str = field(default="custom", metadata={"help": "scenario name"})
    description: str = field(default="", metadata={"help": "one-line description"})
    engine: str = field(default="kinematic", metadata={"help": "kinematic | mujoco | batch"})
    controller: str = field(default="ppc", metadata={"help": "ppc | smc | pid"})
    observer: str = field(default="asmdob", metadata={"help": "asmdob | eso | none"})
    duration: float = field(default=10.0, metadata={"help": "simulated time (s)"})
    seed: int = field(default=0, metadata={"help": "seed of all noise"})
    control_dt: float = field(
        default=0.0, metadata={"help": "control period (s); 0 = engine default (1 ms / 10 ms)"}
    )
    plant_dt: float = field(default=2.5e-4, metadata={"help": "kinematic RK4 step (s)"})
    steady_from: float = field(default=5.0, metadata={"help": "steady-state window start (s)"})
    settle_tol: float = field(default=0.05, metadata={"help": "estimation settle tolerance"})
    initial: InitialConfig = field(default_factory=InitialConfig)
    reference: ReferenceConfig = field(default_factory=ReferenceConfig)
    disturbance: DisturbanceConfig = field(default_factory=DisturbanceConfig)
    limits: LimitsConfig = field(default_factory=LimitsConfig)
    funnel: FunnelConfig = field(default_factory=FunnelConfig)
    ppc: PPCConfig = field(default_factory=PPCConfig)
    smc: SMCConfig = field(default_factory=SMCConfig)
    pid: PIDConfig = field(default_factory=PIDConfig)
    asmdob: ASMDOBConfig = field(default_factory=ASMDOBConfig)
    eso: ESOConfig = field(default_factory=ESOConfig)
    # physics (``--engine mujoco``)
    trolleys: int = field(default=0, metadata={"help": "number of towed trolleys, 0..10"})
    robot: RobotConfig = field(default_factory=RobotConfig)
    trolley: TrolleyConfig = field(default_factory=TrolleyConfig)
    floor: FloorConfig = field(default_factory=FloorConfig)
    mapper: MapperConfig = field(default_factory=MapperConfig)
    video: VideoConfig = field(default_factory=VideoConfig)
    # the kinematic default is the paper's perfect state; physics scenarios are realistic
    sensing: SensingConfig = field(default_factory=lambda: SensingConfig(mode="perfect"))

    @property
    def h(self) -> float:
        """The resolved control period."""
        return self.control_dt if self.control_dt > 0 else DEFAULT_CONTROL_DT[self.engine]


# ----------------------------------------------------------------------------- introspection


def leaves(obj: Any, prefix: str = "") -> list[tuple[str, Any, dataclasses.Field, Any]]:
    """All leaves as ``(dotted_key, annotation, field, value)``."""
    out = []
    hints = typing.get_type_hints(type(obj))
    for f in dataclasses.fields(obj):
        val = getattr(obj, f.name)
        key = prefix + f.name
        if dataclasses.is_dataclass(val):
            out.extend(leaves(val, key + "."))
        else:
            out.append((key, hints[f.name], f, val))
    return out


def type_name(tp: Any) -> str:
    origin = typing.get_origin(tp)
    if origin in (tuple,):
        args = typing.get_args(tp)
        return f"{len(args)} floats" if Ellipsis not in args else "floats"
    if origin in (list,):
        return "list of lists (JSON)"
    return getattr(tp, "__name__", str(tp))


def help_config(cfg: ScenarioConfig) -> str:
    rows = [(k, type_name(tp), json.dumps(_jsonable(v)), f.metadata.get("help", ""))
            for k, tp, f, v in leaves(cfg)]
    w = [max(len(r[i]) for r in rows) for i in range(3)]
    lines = [f"{'key':<{w[0]}}  {'type':<{w[1]}}  {'default':<{w[2]}}  meaning"]
    lines += [f"{a:<{w[0]}}  {b:<{w[1]}}  {c:<{w[2]}}  {d}" for a, b, c, d in rows]
    return "\n".join(lines)


def _jsonable(v: Any) -> Any:
    if isinstance(v, float) and not math.isfinite(v):
        return str(v)
    if isinstance(v, tuple):
        return [_jsonable(x) for x in v]
    if isinstance(v, list):
        return [_jsonable(x) for x in v]
    return v


def to_dict(cfg: Any) -> dict:
    """JSON-safe nested dict of a config (inf and nan as strings)."""
    return _jsonable_tree(dataclasses.asdict(cfg))


def _jsonable_tree(d: Any) -> Any:
    if isinstance(d, dict):
        return {k: _jsonable_tree(v) for k, v in d.items()}
    return _jsonable(d)


# ----------------------------------------------------------------------------- overrides


def _parse_float(key: str, text: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise ConfigError(key, f"expected a number, got {text!r}") from None


def coerce(key: str, tp: Any, text: str) -> Any:
    """Turn the text of ``--set key=text`` into a value of type ``tp``."""
    origin = typing.get_origin(tp)
    if tp is bool:
        t = text.strip().lower()
        if t in ("1", "true", "yes", "on"):
            return True
        if t in ("0", "false", "no", "off"):
            return False
        raise ConfigError(key, f"expected true or false, got {text!r}")
    if tp is int:
        try:
            return int(text)
        except ValueError:
            raise ConfigError(key, f"expected an integer, got {text!r}") from None
    if tp is float:
        return _parse_float(key, text)
    if tp is str:
        return text
    if origin is tuple or origin is list or isinstance(tp, types.GenericAlias):
        s = text.strip()
        try:
            val = json.loads(s) if s.startswith("[") else [float(x) for x in s.split(",") if x]
        except (ValueError, json.JSONDecodeError):
            raise ConfigError(key, f"expected a JSON list or comma-separated numbers, got {text!r}"
                              ) from None
        args = typing.get_args(tp)
        if origin is tuple:
            n = len(args) if Ellipsis not in args else None
            if not isinstance(val, list) or (n is not None and len(val) != n):
                raise ConfigError(key, f"expected {n} numbers, got {text!r}")
            try:
                return tuple(float(x) for x in val)
            except (TypeError, ValueError):
                raise ConfigError(key, f"expected numbers, got {text!r}") from None
        if not isinstance(val, list) or not all(isinstance(r, list) for r in val):
            raise ConfigError(key, f"expected a list of lists, got {text!r}")
        try:
            return [[float(x) for x in r] for r in val]
        except (TypeError, ValueError):
            raise ConfigError(key, f"expected numbers in the list, got {text!r}") from None
    raise ConfigError(key, f"unsupported type {tp}")


def apply_override(cfg: Any, key: str, text: str) -> None:
    """Apply one ``key=value`` override in place."""
    table = {k: (tp, f) for k, tp, f, _ in leaves(cfg)}
    if key not in table:
        near = difflib.get_close_matches(key, list(table), n=1, cutoff=0.5)
        hint = f" (did you mean {near[0]!r}?)" if near else ""
        raise ConfigError(key, f"unknown key{hint}; see --help-config")
    tp, _ = table[key]
    value = coerce(key, tp, text)
    *path, last = key.split(".")
    obj = cfg
    for p in path:
        obj = getattr(obj, p)
    setattr(obj, last, value)


def parse_set(items: list[str]) -> list[tuple[str, str]]:
    out = []
    for it in items:
        if "=" not in it:
            raise ConfigError("--set", f"expected key=value, got {it!r}")
        k, v = it.split("=", 1)
        out.append((k.strip(), v))
    return out


# ----------------------------------------------------------------------------- validation

# Leaves that may hold these non-finite values (everything else must be a finite number).
_INF_OK = ("limits.v_max", "limits.w_max", "video.t_start", "video.t_end")
_NAN_OK = ("initial.theta",)


@functools.lru_cache(maxsize=1)
def physics_dt() -> float:
    """The physics step of ``models/atcr.xml`` (``<option timestep>``), read once, no compile."""
    from .world.robot import ROBOT_XML

    opt = ET.parse(ROBOT_XML).getroot().find("option")
    ts = opt.get("timestep") if opt is not None else None
    return float(ts) if ts is not None else 0.002  # MuJoCo's default timestep


@functools.lru_cache(maxsize=1)
def trolley_parts_mass() -> float:
    """Mass of a trolley's wheels and forks (``cfg.trolley.mass`` must exceed it + 0.5 kg)."""
    import mujoco

    from .world.trolleys import TROLLEY_XML

    spec = mujoco.MjSpec.from_file(str(TROLLEY_XML))  # parse only, never compiled
    return float(sum(g.mass for b in spec.bodies if b.name != "frame" for g in b.geoms))


def _choice(key: str, value: str, allowed: tuple[str, ...]) -> None:
    if value not in allowed:
        raise ConfigError(key, f"unknown value {value!r}; allowed: {', '.join(allowed)}")


def _positive(key: str, value: float, unit: str = "") -> None:
    if not (value > 0 and math.isfinite(value)):
        raise ConfigError(key, f"must be > 0{unit}, got {value}")


def _nonneg(key: str, value: float, what: str = "") -> None:
    if not value >= 0:
        raise ConfigError(key, f"must be >= 0{what}, got {value}")


def _friction(key: str, value: float) -> None:
    _nonneg(key, value, " (a friction coefficient)")


def _open_unit(key: str, value: float) -> None:
    if not 0 < value < 1:
        raise ConfigError(key, f"must be in (0, 1), got {value}")


def _flat(v: Any) -> list:
    if isinstance(v, (list, tuple)):
        return [x for item in v for x in _flat(item)]
    return [v]


def _finite(cfg: ScenarioConfig) -> None:
    """No NaN or infinity where a number is needed (``--set floor.mu=nan`` and the like)."""
    for key, _, _, val in leaves(cfg):
        for x in _flat(val):
            if not isinstance(x, float) or math.isfinite(x):
                continue
            if math.isnan(x) and key not in _NAN_OK:
                raise ConfigError(key, "must be a finite number, got nan")
            if math.isinf(x) and key not in _INF_OK:
                raise ConfigError(key, f"must be a finite number, got {x}")


def _rows(key: str, rows: list[list[float]], width: int, layout: str) -> None:
    for i, r in enumerate(rows):
        if len(r) != width:
            raise ConfigError(key, f"row {i} must be {layout}, got {r}")


def _check_steps(cfg: ScenarioConfig) -> None:
    if cfg.control_dt < 0:
        raise ConfigError("control_dt", f"must be > 0 (or 0 for the engine default), got "
                          f"{cfg.control_dt}")
    _positive("plant_dt", cfg.plant_dt, " s")
    h = cfg.h
    if cfg.engine == "kinematic":
        step, name = cfg.plant_dt, "plant_dt"
    else:
        step, name = physics_dt(), "the physics step (models/atcr.xml)"
    ratio = h / step
    if abs(ratio - round(ratio)) > 1e-9 * max(1.0, ratio) or round(ratio) < 1:
        raise ConfigError("control_dt", f"must be a whole multiple of {name} = {step:g} s "
                          f"(e.g. {step * max(1, round(ratio)):g}), got {h:g}")
    if int(round(cfg.duration / h)) < 1:
        raise ConfigError("duration", f"must be at least one control period ({h:g} s), got "
                          f"{cfg.duration}")


def _check_funnel(cfg: ScenarioConfig) -> None:
    f = cfg.funnel
    for i, ax in enumerate("x y theta".split()):
        if not 0 < f.eps[i] <= 1:
            raise ConfigError("funnel.eps", f"must be in (0, 1] per axis, got {f.eps[i]} ({ax})")
        if not f.rho_inf[i] > 0:
            raise ConfigError("funnel.rho_inf", f"must be > 0, got {f.rho_inf[i]} ({ax})")
        if not f.rho0[i] > f.rho_inf[i]:
            raise ConfigError("funnel.rho0", f"must be > rho_inf per axis (rho0 > rho_inf > 0), "
                              f"got rho0={f.rho0[i]} rho_inf={f.rho_inf[i]} ({ax})")
        if not f.k_rho[i] > 0:
            raise ConfigError("funnel.k_rho", f"must be > 0, got {f.k_rho[i]} ({ax})")
    if not 0 < f.r_max < 1:
        raise ConfigError("funnel.r_max", f"must be in (0, 1), got {f.r_max}")


def _check_gains(cfg: ScenarioConfig) -> None:
    h = cfg.h
    p = cfg.ppc
    for name in ("k1", "k2", "k3", "k3_theta", "phi_dot_tau", "eta_floor"):
        _positive(f"ppc.{name}", getattr(p, name))
    for name in ("k1_theta", "k2_theta", "delta"):  # 0 = "same as k1/k2" / exact sgn
        _nonneg(f"ppc.{name}", getattr(p, name))
    _open_unit("ppc.p", p.p)
    a = cfg.asmdob
    for name in ("c1", "c2", "kd", "lambda0", "lambda1", "lambda2", "lambda3"):
        _positive(f"asmdob.{name}", getattr(a, name))
    _open_unit("asmdob.alpha1", a.alpha1)
    if a.c1 * h >= 2:
        raise ConfigError("asmdob.c1", f"explicit Euler needs c1*h < 2: c1 < {2 / h:g} at "
                          f"control_dt={h}, got {a.c1}")
    for k in ("ks", "delta"):
        _nonneg(f"asmdob.{k}", getattr(a, k))
    _positive("eso.omega_o", cfg.eso.omega_o)
    for sect, names in (("pid", ("kp", "ki", "kd", "kp_theta", "ki_theta", "kd_theta")),
                        ("smc", ("lam", "k", "K", "K_theta", "delta"))):
        for name in names:
            _nonneg(f"{sect}.{name}", getattr(getattr(cfg, sect), name))
    for name in ("tau_d", "i_max", "phi_dot_tau"):
        _positive(f"pid.{name}", getattr(cfg.pid, name))
    _positive("smc.phi_dot_tau", cfg.smc.phi_dot_tau)


def _check_reference(cfg: ScenarioConfig) -> None:
    r = cfg.reference
    _positive("reference.speed", r.speed, " m/s")
    _nonneg("reference.ramp", r.ramp, " s")
    if r.kind == "circle":
        _positive("reference.radius", r.radius, " m")
    elif r.kind == "lemniscate":
        _positive("reference.size", r.size, " m")
    else:
        _rows("reference.waypoints", r.waypoints, 2, "[x, y]")
        if len(r.waypoints) < 2:
            raise ConfigError("reference.waypoints", "needs at least two [x, y] points, got "
                              f"{len(r.waypoints)}")
        _positive("reference.accel", r.accel, " m/s^2")
        _nonneg("reference.lat_accel", r.lat_accel, " m/s^2 (0 = no limit)")
    d = cfg.disturbance
    _rows("disturbance.sines", d.sines, 4, "[channel, amplitude, omega, phase]")
    for i, row in enumerate(d.sines):
        if row[0] not in (0, 1, 2):
            raise ConfigError("disturbance.sines", f"row {i}: channel must be 0, 1 or 2, got "
                              f"{row[0]:g}")
    for i, s in enumerate(d.noise_std):
        _nonneg("disturbance.noise_std", s, f" per channel (channel {i})")
    _positive("disturbance.noise_band_hz", d.noise_band_hz, " Hz")
    for ax in ("v_max", "w_max"):
        if not getattr(cfg.limits, ax) > 0:
            raise ConfigError(f"limits.{ax}", f"must be > 0 (inf = no limit), got "
                              f"{getattr(cfg.limits, ax)}")


def _check_physics(cfg: ScenarioConfig) -> None:
    """World parameters (checked for every engine: a kinematic config may be switched)."""
    from .world.floor import check_patches
    from .world.trolleys import MAX_TROLLEYS

    n = cfg.trolleys
    if isinstance(n, bool) or not isinstance(n, int) or not 0 <= n <= MAX_TROLLEYS:
        raise ConfigError("trolleys", f"must be an integer in [0, {MAX_TROLLEYS}], got {n}")
    fl = cfg.floor
    _friction("floor.mu", fl.mu)
    _friction("floor.mu_step_value", fl.mu_step_value)
    _positive("floor.size", fl.size, " m")
    _rows("floor.patches", fl.patches, 5, "[x0, y0, x1, y1, mu]")
    for i, patch in enumerate(fl.patches):
        if not patch[4] >= 0:
            raise ConfigError("floor.patches", f"patch {i}: mu must be >= 0 (a friction "
                              f"coefficient), got {patch[4]}")
    try:
        check_patches(fl.patches, fl.size)
    except ValueError as exc:
        raise ConfigError("floor.patches", str(exc)) from None
    ro = cfg.robot
    _friction("robot.wheel_friction", ro.wheel_friction)
    for name, unit in (("mass", " kg"), ("speed_kp", " N*m*s/rad"), ("speed_ki", " N*m/rad"),
                       ("gear_ratio", ""), ("wheel_torque_limit", " N*m"),
                       ("wheel_speed_limit", " rad/s")):
        _positive(f"robot.{name}", getattr(ro, name), unit)
    for name, unit in (("wheel_damping", " N*m*s/rad"), ("rotor_inertia", " kg*m^2"),
                       ("gearbox_inertia", " kg*m^2"), ("tyre_stiffness", " N/m (0 = off)"),
                       ("tyre_damping", " N*s/m")):
        _nonneg(f"robot.{name}", getattr(ro, name), unit)
    from .world.trolleys import COUPLINGS

    tr = cfg.trolley
    _friction("trolley.caster_friction", tr.caster_friction)
    for name in ("rolling_resistance", "caster_damping", "swivel_damping"):
        _nonneg(f"trolley.{name}", getattr(tr, name))
    _nonneg("trolley.payload", tr.payload, " kg")
    _choice("trolley.coupling", tr.coupling, COUPLINGS)
    _positive("trolley.drawbar_stiffness", tr.drawbar_stiffness, " N/m")
    _nonneg("trolley.drawbar_damping", tr.drawbar_damping, " N*s/m")
    for name in ("tether_length", "hitch_length"):
        _positive(f"trolley.{name}", getattr(tr, name), " m")
    if len(tr.rope_solref) != 2:
        raise ConfigError("trolley.rope_solref", "must be 2 numbers [timeconst, dampratio], "
                          f"got {list(tr.rope_solref)}")
    if n > 0:
        least = trolley_parts_mass() + 0.5
        if not tr.mass > least:
            raise ConfigError("trolley.mass", f"must be > {least:g} kg (wheels and forks + "
                              f"0.5 kg frame), got {tr.mass}")
    mp = cfg.mapper
    _nonneg("mapper.track_factor", mp.track_factor, " (0 = from the calibration)")
    _positive("mapper.wheel_accel_max", mp.wheel_accel_max, " rad/s^2")
    _nonneg("mapper.wheel_speed_max", mp.wheel_speed_max, " rad/s (0 = the robot's limit)")
    _friction("mapper.mu", mp.mu)
    cfg.sensing.check()
    if cfg.engine == "kinematic" and cfg.sensing.mode != "perfect":
        raise ConfigError("sensing.mode", f"{cfg.sensing.mode!r} needs a physics engine "
                          "(mujoco, batch); allowed with the kinematic engine: perfect")


def _check_initial(cfg: ScenarioConfig) -> None:
    """``e(0) = q(0) − q_d(0)`` must start inside the funnel on x and y (``|e_i| < ε_i ρ_i0``).

    The heading is not checked: its error is taken against the controller's first command
    ``φ(0)``, not the path direction, and ``initial.theta = nan`` aligns it exactly.
    """
    from .factory import make_reference

    try:
        p = make_reference(cfg).sample(0.0).p
    except ValueError as exc:
        raise ConfigError("reference.waypoints", str(exc)) from None
    f = cfg.funnel
    for i, ax in enumerate("xy"):
        pd = float(np.asarray(p).reshape(-1, 2)[0, i])
        e = getattr(cfg.initial, ax) - pd
        bound = f.eps[i] * f.rho0[i]
        if not abs(e) < bound:
            raise ConfigError(
                f"initial.{ax}",
                f"starts outside the funnel by {abs(e) - bound:.4g} m: |e_{ax}(0)| = "
                f"{abs(e):.4g} >= eps*rho0 = {bound:.4g} (reference {ax}_d(0) = {pd:.4g}); "
                f"allowed: {ax} in ({pd - bound:.4g}, {pd + bound:.4g}), or widen funnel.rho0")


def validate(cfg: ScenarioConfig) -> ScenarioConfig:
    """Check ranges; raise :class:`ConfigError` naming the field and the allowed values.

    Nothing is compiled or simulated: the physics step is read from ``models/atcr.xml``.
    """
    _choice("engine", cfg.engine, ENGINES)
    _choice("controller", cfg.controller, CONTROLLERS)
    _choice("observer", cfg.observer, OBSERVERS)
    _choice("reference.kind", cfg.reference.kind, REFERENCES)
    for k in ("ppc.phi_dot", "pid.phi_dot", "smc.phi_dot"):
        sect, name = k.split(".")
        _choice(k, getattr(getattr(cfg, sect), name), ("analytic", "filter"))
    if isinstance(cfg.seed, bool) or not isinstance(cfg.seed, int) or cfg.seed < 0:
        raise ConfigError("seed", f"must be an integer >= 0, got {cfg.seed}")
    _finite(cfg)
    v = cfg.video
    from .render.video import CAMERAS

    _choice("video.camera", v.camera, CAMERAS)
    for name in ("width", "height"):
        val = getattr(v, name)
        if val < 16 or val % 2:
            raise ConfigError(f"video.{name}", f"must be an even number of pixels >= 16, got {val}")
    _positive("video.fps", v.fps)
    _positive("duration", cfg.duration, " s")
    _check_steps(cfg)
    if not cfg.steady_from >= 0:
        raise ConfigError("steady_from", f"must be >= 0 s, got {cfg.steady_from}")
    _positive("settle_tol", cfg.settle_tol)
    _check_funnel(cfg)
    _check_gains(cfg)
    _check_reference(cfg)
    _check_physics(cfg)
    _check_initial(cfg)
    return cfg
