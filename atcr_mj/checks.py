"""Range checks shared by every config dataclass: each raises a one-line
:class:`~atcr_mj.errors.ConfigError` that names the dotted key and what is allowed.

>>> from atcr_mj.checks import positive
>>> positive("eso.omega_o", -1.0, " rad/s")
Traceback (most recent call last):
...
atcr_mj.errors.ConfigError: eso.omega_o: must be > 0 rad/s, got -1.0

A config dataclass calls them from its ``check(prefix)`` method, which its ``__post_init__``
runs at construction (as mink checks a task's gains in ``Task.__init__``) and
:func:`atcr_mj.config.validate` runs again after ``--set`` overrides.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

from .errors import ConfigError


def _number(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def choice(key: str, value: str, allowed: Sequence[str]) -> None:
    if value not in allowed:
        raise ConfigError(key, f"unknown value {value!r}; allowed: {', '.join(allowed)}")


def positive(key: str, value: Any, unit: str = "", upper: float = math.inf) -> None:
    """``0 < value < upper`` and finite."""
    if not (_number(value) and math.isfinite(value) and 0 < value < upper):
        bound = "" if upper == math.inf else f" and < {upper:g}{unit}"
        raise ConfigError(key, f"must be > 0{unit}{bound}, got {value}")


def nonneg(key: str, value: Any, what: str = "") -> None:
    """``value >= 0`` and finite."""
    if not (_number(value) and math.isfinite(value) and value >= 0):
        raise ConfigError(key, f"must be >= 0{what}, got {value}")


def friction(key: str, value: Any) -> None:
    nonneg(key, value, " (a friction coefficient)")


def open_unit(key: str, value: Any) -> None:
    if not (_number(value) and 0 < value < 1):
        raise ConfigError(key, f"must be in (0, 1), got {value}")


def integer(key: str, value: Any, lo: int, hi: int | None = None, what: str = "") -> None:
    """An ``int`` (not a bool) in ``[lo, hi]``."""
    ok = isinstance(value, int) and not isinstance(value, bool) and value >= lo
    if not ok or (hi is not None and value > hi):
        span = f"in [{lo}, {hi}]" if hi is not None else f">= {lo}"
        raise ConfigError(key, f"must be an integer {span}{what}, got {value!r}")


def rows(key: str, table: list[list[float]], width: int, layout: str) -> None:
    for i, r in enumerate(table):
        if len(r) != width:
            raise ConfigError(key, f"row {i} must be {layout}, got {r}")
