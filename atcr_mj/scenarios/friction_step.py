"""Scenario ``friction_step`` (run it: ``atcr-mj run friction_step``)."""

from __future__ import annotations

from ..config import ScenarioConfig
from ._registry import scenario
from .physics import on_path, polyline_with_arcs, use_physics


@scenario
def friction_step() -> ScenarioConfig:
    """Straight then a 90° turn; the floor friction drops from 0.8 to 0.2 mid-run."""
    cfg = ScenarioConfig(name="friction_step", description="Straight and turn, floor mu "
                         "0.8 -> 0.2 at t = 10 s, robot alone", duration=22.0)
    cfg.reference.kind = "waypoints"
    cfg.reference.waypoints = polyline_with_arcs([(0, 0), (8, 0), (8, 8)], radius=2.0)
    cfg.reference.speed = 0.8
    cfg.reference.accel = 0.3
    cfg.reference.lat_accel = 0.3
    cfg.floor.mu = 0.8
    cfg.floor.mu_step_time = 10.0
    cfg.floor.mu_step_value = 0.2
    return on_path(use_physics(cfg))
