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


def get(name: str) -> ScenarioConfig:
    if name not in REGISTRY:
        raise ConfigError("scenario", f"unknown scenario {name!r}; allowed: "
                          f"{', '.join(sorted(REGISTRY))}")
    return REGISTRY[name]()
