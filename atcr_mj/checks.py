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

import argparse
import math
import re
from collections.abc import Callable, Sequence
from typing import Any

from .errors import ConfigError


def shown(value: Any, n: int = 60) -> str:
    """``repr(value)`` cut to about ``n`` characters, for messages: a 5000-digit number or a
    long pasted list is echoed by its start and its length, keeping the error one short line."""
    text = repr(value)
    return text if len(text) <= n else f"{text[:n]}... ({len(text)} characters)"


def _number(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def choice(key: str, value: str, allowed: Sequence[str]) -> None:
    if value not in allowed:
        raise ConfigError(key, f"unknown value {shown(value)}; allowed: {', '.join(allowed)}")


def positive(key: str, value: Any, unit: str = "", upper: float = math.inf) -> None:
    """``0 < value < upper`` and finite."""
    if not (_number(value) and math.isfinite(value) and 0 < value < upper):
        bound = "" if upper == math.inf else f" and < {upper:g}{unit}"
        raise ConfigError(key, f"must be > 0{unit}{bound}, got {shown(value)}")


def nonneg(key: str, value: Any, what: str = "") -> None:
    """``value >= 0`` and finite."""
    if not (_number(value) and math.isfinite(value) and value >= 0):
        raise ConfigError(key, f"must be >= 0{what}, got {shown(value)}")


def friction(key: str, value: Any) -> None:
    nonneg(key, value, " (a friction coefficient)")


def open_unit(key: str, value: Any) -> None:
    if not (_number(value) and 0 < value < 1):
        raise ConfigError(key, f"must be in (0, 1), got {shown(value)}")


def integer(key: str, value: Any, lo: int, hi: int | None = None, what: str = "") -> None:
    """An ``int`` (not a bool) in ``[lo, hi]``."""
    ok = isinstance(value, int) and not isinstance(value, bool) and value >= lo
    if not ok or (hi is not None and value > hi):
        span = f"in [{lo}, {hi}]" if hi is not None else f">= {lo}"
        raise ConfigError(key, f"must be an integer {span}{what}, got {shown(value)}")


def between(key: str, value: Any, lo: float, hi: float, unit: str = "", what: str = "") -> None:
    """A finite number (not a bool) in ``[lo, hi]``."""
    if not (_number(value) and math.isfinite(value) and lo <= value <= hi):
        raise ConfigError(key, f"must be in [{lo:g}, {hi:g}]{unit}{what}, got {shown(value)}")


IDENTIFIER = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_-]{0,63}")
"""A name that is safe as one path component: letters, digits, ``_`` and ``-``."""


def identifier(key: str, value: Any) -> None:
    """A plain file-name-safe identifier (it becomes a folder name under ``renders/``)."""
    if not (isinstance(value, str) and IDENTIFIER.fullmatch(value)):
        raise ConfigError(key, f"must be 1-64 letters, digits, '_' or '-' (not starting with "
                          f"'-'; it names the output folder), got {shown(value)}")


def cli_int(lo: int, hi: int | None = None) -> Callable[[str], int]:
    """An argparse ``type`` for an integer option in ``[lo, hi]``: a bad value is argparse's
    one-line usage error (exit 2) naming the option, before anything runs."""
    span = f">= {lo}" if hi is None else f"in [{lo}, {hi}]"
    return _cli(int, f"an integer {span}", lambda v: v >= lo and (hi is None or v <= hi))


def cli_float(hi: float = math.inf) -> Callable[[str], float]:
    """An argparse ``type`` for a finite number in ``(0, hi]``."""
    span = "> 0" if hi == math.inf else f"in (0, {hi:g}]"
    return _cli(float, f"a number {span}", lambda v: math.isfinite(v) and 0 < v <= hi)


def _cli(convert: Callable[[str], Any], what: str, ok: Callable[[Any], bool]
         ) -> Callable[[str], Any]:
    """The parser of :func:`cli_int` / :func:`cli_float`: no ``_`` digit separators."""

    def parse(text: str) -> Any:
        try:
            if "_" in text:
                raise ValueError(text)
            value = convert(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be {what}, got {shown(text)}") from None
        if not ok(value):
            raise argparse.ArgumentTypeError(f"must be {what}, got {value}")
        return value

    return parse


def rows(key: str, table: list[list[float]], width: int, layout: str) -> None:
    for i, r in enumerate(table):
        if len(r) != width:
            raise ConfigError(key, f"row {i} must be {layout}, got {r}")
