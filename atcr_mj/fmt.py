"""Numbers for people: the one formatting helper of every table, report and summary line.

    >>> sig(0.0011372926115080229)
    '0.00114'
    >>> sig(1200.0), sig(223.6, 4), sig(0.054), sig(0.0)
    ('1200', '223.6', '0.0540', '0')
    >>> mm(0.0011372926115080229)
    '1.14 mm'
    >>> mm(0.2236, 4, unit=False), mm(0.3, 4, unit=False)
    ('223.6', '300.0')

Why: fixed decimals (``f"{x:.4f}"``) print the millimetre errors of the physics runs as
``0.0000`` and ``repr`` prints 17 digits; ``f"{x:.3g}"`` switches to ``1.2e+03`` for 1200.
:func:`sig` rounds to ``n`` significant figures and writes the result positionally, with an
exponent only outside ``[1e-4, 1e9)``; significant trailing zeros are kept (``0.0540``,
``300.0``: a column of one precision reads as one), digits left of the point are never
rounded away (``1234.5`` → ``1230``, ``1200`` stays ``1200``). :func:`mm` writes a length
given in metres in millimetres. Config values (a duration, ``steady_from``, a tolerance)
are inputs, not measurements: :func:`given` prints them as they were set (``%g``).
"""

from __future__ import annotations

import math
from typing import Any

NONE = "—"
"""What a missing value (``None``) prints as."""


def sig(x: Any, n: int = 3) -> str:
    """``x`` rounded to ``n`` significant figures, without an exponent for
    ``1e-4 <= |x| < 1e9``; ``None`` → ``"—"``, ``nan``/``inf`` as Python writes them,
    booleans and ints as they are."""
    if x is None:
        return NONE
    if isinstance(x, (bool, int)):
        return str(x)
    x = float(x)
    if not math.isfinite(x):
        return str(x)
    if x == 0:
        return "0"
    mag = abs(x)
    if not 1e-4 <= mag < 1e9:
        return f"{x:.{n - 1}e}"
    decimals = n - 1 - math.floor(math.log10(mag))
    r = round(x, decimals)
    if r != 0 and math.floor(math.log10(abs(r))) > math.floor(math.log10(mag)):
        decimals -= 1  # rounding added a digit (999.6 -> 1000): one decimal fewer
    return str(int(round(r))) if decimals <= 0 else f"{r:.{decimals}f}"


def mm(x_m: Any, n: int = 3, unit: bool = True) -> str:
    """A length in metres written in millimetres to ``n`` significant figures
    (``unit=False`` for a table whose header names the unit); ``None`` → ``"—"``."""
    if x_m is None:
        return NONE
    text = sig(float(x_m) * 1000.0, n)
    return f"{text} mm" if unit else text


def given(x: Any) -> str:
    """A config value as it was set (``%g``: ``5.0`` → ``"5"``, ``0.05`` → ``"0.05"``);
    ``None`` → ``"—"``."""
    if x is None:
        return NONE
    return f"{x:g}" if isinstance(x, float) else str(x)
