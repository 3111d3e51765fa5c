"""Scenario ``airport_route`` (run it: ``atcr-mj run airport_route``)."""

from __future__ import annotations

from ..config import ScenarioConfig
from ._registry import scenario
from .physics import on_path, polyline_with_arcs, use_physics


@scenario
def airport_route() -> ScenarioConfig:
    """A concourse route with 3 trolleys: straights, two 90° turns, a U-turn, a wet patch."""
    cfg = ScenarioConfig(name="airport_route", description="Concourse route: straights, 90 "
                         "deg turns, a U-turn, wet patch mu 0.2 on dry 0.8, 3 trolleys, "
                         "<= 1 m/s", duration=50.0)
    cfg.reference.kind = "waypoints"
    # 90° left, 90° left, then a U-turn (two 90° rights of radius 1.5 m), back east
    cfg.reference.waypoints = polyline_with_arcs(
        [(0, 0), (12, 0), (12, 7), (5, 7), (5, 10), (14, 10)], radius=1.5)
    cfg.reference.speed = 1.0
    cfg.reference.accel = 0.3
    cfg.reference.lat_accel = 0.25
    cfg.trolleys = 3
    cfg.floor.mu = 0.8
    cfg.floor.patches = [[4.0, -1.5, 7.5, 1.5, 0.2]]
    return on_path(use_physics(cfg))
