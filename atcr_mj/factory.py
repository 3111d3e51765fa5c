"""Build the control objects a config names: reference, funnel, observer, controller."""

from __future__ import annotations

from .config import ScenarioConfig
from .control.asmdob import ASMDOB
from .control.baselines import PID, SMC
from .control.controller import Controller
from .control.eso import ESO
from .control.funnel import Funnel
from .control.observer import NoObserver, Observer
from .control.ppc import PPC
from .control.reference import Circle, Lemniscate, Ramped, Reference, WaypointPath


def make_reference(cfg: ScenarioConfig) -> Reference:
    r = cfg.reference
    if r.kind == "waypoints":  # starts and ends at rest by its own speed profile
        return WaypointPath(r.waypoints, r.speed, r.accel, r.lat_accel)
    cx, cy = r.center
    ref: Reference
    if r.kind == "circle":
        ref = Circle(r.radius, r.speed, (cx, cy), r.phase)
    else:
        ref = Lemniscate(r.size, r.speed, (cx, cy), r.phase)
    return Ramped(ref, r.ramp) if r.ramp > 0 else ref


def make_funnel(cfg: ScenarioConfig) -> Funnel:
    return Funnel(cfg.funnel)


def make_observer(cfg: ScenarioConfig, h: float | None = None) -> Observer:
    """The configured observer at period ``h`` (default: the control period)."""
    h = cfg.h if h is None else h
    if cfg.observer == "asmdob":
        return ASMDOB(cfg.asmdob, h)
    if cfg.observer == "eso":
        return ESO(cfg.eso, h)
    return NoObserver()


def make_controller(cfg: ScenarioConfig, funnel: Funnel) -> Controller:
    if cfg.controller == "ppc":
        return PPC(cfg.ppc, funnel, cfg.h)
    if cfg.controller == "smc":
        return SMC(cfg.smc, cfg.h)
    return PID(cfg.pid, cfg.h)
