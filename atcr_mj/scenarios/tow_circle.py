"""Scenario ``tow_circle`` (run it: ``atcr-mj run tow_circle``)."""

from __future__ import annotations

from ..config import ScenarioConfig
from ._registry import scenario
from .physics import on_path, use_physics


@scenario
def tow_circle() -> ScenarioConfig:
    """R = 3 m at 0.6 m/s towing 3 trolleys on a dry floor."""
    cfg = ScenarioConfig(name="tow_circle", description="Circle R = 3 m at 0.6 m/s with 3 "
                         "trolleys, floor mu 0.8", duration=40.0)
    cfg.reference.radius = 3.0
    cfg.reference.speed = 0.6
    cfg.trolleys = 3
    cfg.floor.mu = 0.8
    return on_path(use_physics(cfg))
