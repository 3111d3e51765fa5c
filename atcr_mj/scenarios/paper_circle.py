"""Scenario ``paper_circle`` (run it: ``atcr-mj run paper_circle``)."""

from __future__ import annotations

from ..config import ScenarioConfig
from ._registry import scenario


@scenario
def paper_circle() -> ScenarioConfig:
    """The paper's Sec. IV: circle x = cos t, y = sin t, its disturbances, start (1.3, 1.2)."""
    return ScenarioConfig(
        name="paper_circle",
        description="Paper Sec. IV: unit circle at 1 rad/s, sine+constant disturbances, "
        "start (1.3, 1.2), heading aligned with the first command",
    )
