"""The paper's switching functions (Notation, Sec. I) and their boundary-layer variants.

``sgn(x)`` is the element-wise sign and ``sgn^a(x) = |x|^a sgn(x)``. In discrete time the
exact sign chatters (in discrete time), so every switching term can take a boundary
layer ``δ > 0``: ``sgn(x) ≈ tanh(x/δ)`` and ``sgn^a(x) ≈ |x|^a tanh(x/δ)``. ``δ = 0`` (the
default everywhere) is the paper's exact form.
"""

from __future__ import annotations

import numpy as np

Array = np.ndarray


def sgn(x: Array, delta: float = 0.0) -> Array:
    """``sign(x)``, or ``tanh(x/δ)`` with a boundary layer ``δ > 0``."""
    if delta > 0:
        return np.tanh(x / delta)
    return np.sign(x)


def sgn_pow(x: Array, a: float, delta: float = 0.0) -> Array:
    """``sgn^a(x) = |x|^a sgn(x)`` (with the same optional boundary layer)."""
    return np.abs(x) ** a * sgn(x, delta)


def d_sgn(x: Array, delta: float = 0.0) -> Array:
    """Derivative of :func:`sgn` with respect to ``x`` (0 a.e. for the exact sign)."""
    if delta > 0:
        return (1.0 - np.tanh(x / delta) ** 2) / delta
    return np.zeros_like(x)


def d_sgn_pow(x: Array, a: float, delta: float = 0.0, floor: float = 1e-3) -> Array:
    """Derivative of :func:`sgn_pow`: ``a |x|^(a-1)`` (+ the boundary-layer term).

    ``|x|^(a-1)`` is unbounded at ``x = 0`` for ``a < 1``; ``|x|`` is floored at ``floor``
    so the derivative stays finite (a documented regularisation used only for ``φ̇``).
    """
    ax = np.maximum(np.abs(x), floor)
    out = a * ax ** (a - 1.0) * (np.abs(sgn(x, delta)) if delta > 0 else 1.0)
    if delta > 0:
        out = out + np.abs(x) ** a * d_sgn(x, delta)
    return out
