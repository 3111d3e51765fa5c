"""The registry of named scenarios. Each is a function returning a :class:`ScenarioConfig`.

``scenarios/<name>.py`` scripts and ``atcr-mj run <name>`` both start from these.
"""

from __future__ import annotations

from collections.abc import Callable

from .config import ScenarioConfig
from .errors import ConfigError

REGISTRY: dict[str, Callable[[], ScenarioConfig]] = {}


def scenario(fn: Callable[[], ScenarioConfig]) -> Callable[[], ScenarioConfig]:
    REGISTRY[fn.__name__] = fn
    return fn


@scenario
def paper_circle() -> ScenarioConfig:
    """The paper's Sec. IV: circle x = cos t, y = sin t, its disturbances, start (1.3, 1.2)."""
    return ScenarioConfig(
        name="paper_circle",
        description="Paper Sec. IV: unit circle at 1 rad/s, sine+constant disturbances, "
        "start (1.3, 1.2), heading aligned with the first command",
    )


@scenario
def tune_lemniscate() -> ScenarioConfig:
    """Held-out tuning scenario: every default gain was chosen here, not on paper_circle.

    A figure-eight at 0.8 m/s with disturbances of other frequencies, phases and a step,
    started off the path. See tools/tune_gains.py and the README section "Gains".
    """
    cfg = ScenarioConfig(
        name="tune_lemniscate",
        description="Held-out gain tuning: lemniscate, other disturbances, start off the path",
    )
    cfg.reference.kind = "lemniscate"
    cfg.reference.size = 2.0
    cfg.reference.speed = 0.8
    cfg.initial.x, cfg.initial.y = 0.5, -0.8
    cfg.disturbance.paper = False
    cfg.disturbance.sines = [[0, 0.4, 0.7, 1.0], [1, 0.3, 1.3, 0.0], [2, 0.1, 0.5, 0.3]]
    cfg.disturbance.constant = (0.0, 0.1, 0.05)
    cfg.disturbance.step_time = 6.0
    cfg.disturbance.step_value = (0.15, -0.1, 0.0)
    cfg.funnel.rho0 = (1.5, 1.5, 1.0)
    return cfg


def get(name: str) -> ScenarioConfig:
    if name not in REGISTRY:
        raise ConfigError("scenario", f"unknown scenario {name!r}; allowed: "
                          f"{', '.join(sorted(REGISTRY))}")
    return REGISTRY[name]()
