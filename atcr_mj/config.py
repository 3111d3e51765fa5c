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
import json
import math
import types
import typing
from dataclasses import dataclass, field
from typing import Any

from .control.asmdob import ASMDOBConfig
from .control.baselines import PIDConfig, SMCConfig
from .control.disturbance import DisturbanceConfig
from .control.eso import ESOConfig
from .control.funnel import FunnelConfig
from .control.mapper import MapperConfig
from .control.ppc import PPCConfig
from .errors import ConfigError
from .world.floor import FloorConfig
from .world.robot import RobotConfig
from .world.trolleys import TrolleyConfig

ENGINES = ("kinematic", "mujoco", "batch")
CONTROLLERS = ("ppc", "smc", "pid")
OBSERVERS = ("asmdob", "eso", "none")
REFERENCES = ("circle", "lemniscate", "waypoints")
DEFAULT_CONTROL_DT = {"kinematic": 1e-3, "mujoco": 1e-2, "batch": 1e-2}


@dataclass
class SensorConfig:
    """Measurement model of the physics engine."""

    noise_pos: float = field(default=0.0, metadata={"help": "position noise std (m)"})
    noise_yaw: float = field(default=0.0, metadata={"help": "heading noise std (rad)"})
    latency: int = field(default=0, metadata={"help": "measurement latency (control ticks)"})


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
    sensors: SensorConfig = field(default_factory=SensorConfig)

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


def _choice(key: str, value: str, allowed: tuple[str, ...]) -> None:
    if value not in allowed:
        raise ConfigError(key, f"unknown value {value!r}; allowed: {', '.join(allowed)}")


def _positive(key: str, value: float) -> None:
    if not (value > 0 and math.isfinite(value)):
        raise ConfigError(key, f"must be > 0, got {value}")


def validate(cfg: ScenarioConfig) -> ScenarioConfig:
    """Check ranges; raise :class:`ConfigError` naming the field and the allowed values."""
    _choice("engine", cfg.engine, ENGINES)
    _choice("controller", cfg.controller, CONTROLLERS)
    _choice("observer", cfg.observer, OBSERVERS)
    _choice("reference.kind", cfg.reference.kind, REFERENCES)
    for k in ("ppc.phi_dot", "pid.phi_dot", "smc.phi_dot"):
        sect, name = k.split(".")
        _choice(k, getattr(getattr(cfg, sect), name), ("analytic", "filter"))
    _positive("duration", cfg.duration)
    if cfg.control_dt < 0:
        raise ConfigError("control_dt", f"must be > 0 (or 0 for the engine default), got "
                          f"{cfg.control_dt}")
    _positive("plant_dt", cfg.plant_dt)
    h = cfg.h
    if cfg.engine == "kinematic":
        ratio = h / cfg.plant_dt
        if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
            raise ConfigError("control_dt", f"must be a whole multiple of plant_dt={cfg.plant_dt}"
                              f", got {h}")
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
    for name in ("k1", "k2", "k3", "k3_theta", "phi_dot_tau", "eta_floor"):
        _positive(f"ppc.{name}", getattr(cfg.ppc, name))
    if not 0 < cfg.ppc.p < 1:
        raise ConfigError("ppc.p", f"must be in (0, 1), got {cfg.ppc.p}")
    a = cfg.asmdob
    for name in ("c1", "c2", "kd", "lambda0", "lambda1", "lambda2", "lambda3"):
        _positive(f"asmdob.{name}", getattr(a, name))
    if not 0 < a.alpha1 < 1:
        raise ConfigError("asmdob.alpha1", f"must be in (0, 1), got {a.alpha1}")
    if a.c1 * h >= 2:
        raise ConfigError("asmdob.c1", f"explicit Euler needs c1*h < 2: c1 < {2 / h:g} at "
                          f"control_dt={h}, got {a.c1}")
    _positive("eso.omega_o", cfg.eso.omega_o)
    for k in ("ks", "delta"):
        if getattr(a, k) < 0:
            raise ConfigError(f"asmdob.{k}", f"must be >= 0, got {getattr(a, k)}")
    for sect, names in (("pid", ("kp", "ki", "kd", "kp_theta", "ki_theta", "kd_theta")),
                        ("smc", ("lam", "k", "K", "K_theta", "delta"))):
        for name in names:
            if getattr(getattr(cfg, sect), name) < 0:
                raise ConfigError(f"{sect}.{name}", "must be >= 0, got "
                                  f"{getattr(getattr(cfg, sect), name)}")
    if cfg.reference.kind == "waypoints" and len(cfg.reference.waypoints) < 2:
        raise ConfigError("reference.waypoints", "needs at least two [x, y] points")
    _positive("reference.speed", cfg.reference.speed)
    if cfg.reference.ramp < 0:
        raise ConfigError("reference.ramp", f"must be >= 0 s, got {cfg.reference.ramp}")
    return cfg
