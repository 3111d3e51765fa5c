"""Scenario ``ice_stress`` (run it: ``atcr-mj run ice_stress``)."""

from __future__ import annotations

from ..config import ScenarioConfig
from ._registry import scenario
from .tow_circle import tow_circle


@scenario
def ice_stress() -> ScenarioConfig:
    """μ = 0.05 with 10 trolleys on the tow circle: the guarantees are expected to fail."""
    cfg = tow_circle()
    cfg.name = "ice_stress"
    cfg.description = "Ice: floor mu 0.05, 10 trolleys, circle R = 3 m at 0.6 m/s"
    cfg.floor.mu = 0.05
    cfg.trolleys = 10
    cfg.duration = 30.0
    return cfg
