"""``--set key=value`` overrides: a dotted key addresses a leaf, its annotation coerces the text.

>>> from atcr_mj.config import ScenarioConfig, apply_override
>>> cfg = ScenarioConfig()
>>> apply_override(cfg, "funnel.rho_inf", "[0.02,0.02,0.05]")
>>> cfg.funnel.rho_inf
(0.02, 0.02, 0.05)

Numbers parse as numbers, booleans as ``true``/``false``, sequences as JSON lists or
comma-separated numbers. An unknown key or a malformed value raises
:class:`~atcr_mj.errors.ConfigError` naming the key (with the nearest known key).
"""

from __future__ import annotations

import difflib
import json
import types
import typing
from typing import Any

from ..errors import ConfigError
from .schema import leaves


def _parse_float(key: str, text: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise ConfigError(key, f"expected a number, got {text!r}") from None


def coerce(key: str, tp: Any, text: str) -> Any:
    """Turn the text of ``--set key=text`` into a value of type ``tp``."""
    origin = typing.get_origin(tp)
    if tp is bool:
        t = text.strip().lower()
        if t in ("1", "true", "yes", "on"):
            return True
        if t in ("0", "false", "no", "off"):
            return False
        raise ConfigError(key, f"expected true or false, got {text!r}")
    if tp is int:
        try:
            return int(text)
        except ValueError:
            raise ConfigError(key, f"expected an integer, got {text!r}") from None
    if tp is float:
        return _parse_float(key, text)
    if tp is str:
        return text
    if origin is tuple or origin is list or isinstance(tp, types.GenericAlias):
        s = text.strip()
        try:
            val = json.loads(s) if s.startswith("[") else [float(x) for x in s.split(",") if x]
        except (ValueError, json.JSONDecodeError):
            raise ConfigError(key, f"expected a JSON list or comma-separated numbers, got {text!r}"
                              ) from None
        args = typing.get_args(tp)
        if origin is tuple:
            n = len(args) if Ellipsis not in args else None
            if not isinstance(val, list) or (n is not None and len(val) != n):
                raise ConfigError(key, f"expected {n} numbers, got {text!r}")
            try:
                return tuple(float(x) for x in val)
            except (TypeError, ValueError):
                raise ConfigError(key, f"expected numbers, got {text!r}") from None
        if not isinstance(val, list) or not all(isinstance(r, list) for r in val):
            raise ConfigError(key, f"expected a list of lists, got {text!r}")
        try:
            return [[float(x) for x in r] for r in val]
        except (TypeError, ValueError):
            raise ConfigError(key, f"expected numbers in the list, got {text!r}") from None
    raise ConfigError(key, f"unsupported type {tp}")


def apply_override(cfg: Any, key: str, text: str) -> None:
    """Apply one ``key=value`` override in place."""
    table = {k: (tp, f) for k, tp, f, _ in leaves(cfg)}
    if key not in table:
        near = difflib.get_close_matches(key, list(table), n=1, cutoff=0.5)
        hint = f" (did you mean {near[0]!r}?)" if near else ""
        raise ConfigError(key, f"unknown key{hint}; see --help-config")
    tp, _ = table[key]
    value = coerce(key, tp, text)
    *path, last = key.split(".")
    obj = cfg
    for p in path:
        obj = getattr(obj, p)
    setattr(obj, last, value)


def parse_set(items: list[str]) -> list[tuple[str, str]]:
    out = []
    for it in items:
        if "=" not in it:
            raise ConfigError("--set", f"expected key=value, got {it!r}")
        k, v = it.split("=", 1)
        out.append((k.strip(), v))
    return out
