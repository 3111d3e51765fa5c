"""The one JSON sanitiser: plain Python values out of configs, metrics and numpy results.

>>> import math, numpy as np
>>> plain({"a": (1.0, np.float64(2.5)), "b": math.inf})
{'a': [1.0, 2.5], 'b': 'inf'}
>>> plain([np.nan, np.int64(3)], nonfinite="null")
[None, 3]

Tuples become lists, numpy scalars and arrays become Python numbers and lists, and a
non-finite float becomes the string ``"inf"``/``"-inf"``/``"nan"`` (config values, which
``--set`` parses back) or ``None`` (``nonfinite="null"``: metrics, where it means "none").
"""

from __future__ import annotations

import math
from typing import Any, Literal

import numpy as np


def plain(obj: Any, nonfinite: Literal["str", "null"] = "str") -> Any:
    """A JSON-safe copy of ``obj`` (see the module docstring)."""
    if isinstance(obj, dict):
        return {k: plain(v, nonfinite) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [plain(v, nonfinite) for v in obj]
    if isinstance(obj, np.ndarray):
        return plain(obj.tolist(), nonfinite)
    if isinstance(obj, (np.floating, np.integer, np.bool_)):
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return str(obj) if nonfinite == "str" else None
    return obj
