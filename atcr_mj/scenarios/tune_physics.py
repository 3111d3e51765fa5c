"""Scenario ``tune_physics`` (run it: ``atcr-mj run tune_physics``)."""

from __future__ import annotations

from ..config import ScenarioConfig
from ._registry import scenario
from .physics import on_path, use_physics


@scenario
def tune_physics() -> ScenarioConfig:
    """Held-out physics tuning: figure-eight at 0.5 m/s, μ = 0.6, 2 trolleys."""
    cfg = ScenarioConfig(name="tune_physics", description="Held-out physics gain tuning: "
                         "lemniscate 0.5 m/s, floor mu 0.6, 2 trolleys", duration=20.0)
    cfg.reference.kind = "lemniscate"
    cfg.reference.size = 2.5
    cfg.reference.speed = 0.5
    cfg.trolleys = 2
    cfg.floor.mu = 0.6
    return on_path(use_physics(cfg))
