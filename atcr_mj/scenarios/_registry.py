"""The scenario registry: ``@scenario`` adds a config factory under its function's name."""

from __future__ import annotations

from collections.abc import Callable

from ..config import ScenarioConfig
from ..errors import ConfigError

REGISTRY: dict[str, Callable[[], ScenarioConfig]] = {}


def scenario(fn: Callable[[], ScenarioConfig]) -> Callable[[], ScenarioConfig]:
    REGISTRY[fn.__name__] = fn
    return fn


def get(name: str) -> ScenarioConfig:
    """A fresh config of the named scenario (raises ConfigError naming the allowed ones)."""
    if name not in REGISTRY:
        raise ConfigError("scenario", f"unknown scenario {name!r}; allowed: "
                          f"{', '.join(sorted(REGISTRY))}")
    return REGISTRY[name]()
