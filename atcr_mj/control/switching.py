"""The paper's switching functions (Notation, Sec. I) and their boundary-layer variants.

``sgn(x)`` is the element-wise sign and ``sgn^a(x) = |x|^a sgn(x)``. In discrete time the
exact sign chatters (in discrete time), so every switching term can take a boundary
layer ``δ > 0``: ``sgn(x) ≈ tanh(x/δ)`` and ``sgn^a(x) ≈ |x|^a tanh(x/δ)``. ``δ = 0`` (the
default everywhere) is the paper's exact form.
"""

from __future__ import annotations

import numpy as np

from .compiled import kernel, np_max, ufunc_of

Array = np.ndarray

# One implementation per law: the scalar kernels below (``*_1``) are what compiled callers
# (the PPC tick, the ASMDOB update) inline; the array functions are their numpy ufuncs
# (:func:`~atcr_mj.control.compiled.ufunc_of`: no numpy twin).


@kernel(inline="always")
def sgn_1(x: float, delta: float) -> float:
    """``sign(x)`` (numpy's: 0 at 0, NaN at NaN), or ``tanh(x/δ)`` with ``δ > 0``."""
    if delta > 0:
        return np.tanh(x / delta)
    if x > 0:
        return 1.0
    if x < 0:
        return -1.0
    return 0.0 if x == 0 else x


@kernel(inline="always")
def sgn_pow_1(x: float, a: float, delta: float) -> float:
    return np.abs(x) ** a * sgn_1(x, delta)


@kernel(inline="always")
def d_sgn_1(x: float, delta: float) -> float:
    if delta > 0:
        return (1.0 - np.tanh(x / delta) ** 2) / delta
    return 0.0


@kernel(inline="always")
def d_sgn_pow_1(x: float, a: float, delta: float, floor: float) -> float:
    ax = np.abs(x)
    ax = np_max(ax, floor)
    out = a * ax ** (a - 1.0) * (np.abs(sgn_1(x, delta)) if delta > 0 else 1.0)
    if delta > 0:
        out = out + np.abs(x) ** a * d_sgn_1(x, delta)
    return out


_F2, _F3, _F4 = "float64(float64, float64)", "float64(float64, float64, float64)", \
    "float64(float64, float64, float64, float64)"


def sgn(x: Array, delta: float = 0.0) -> Array:
    """``sign(x)``, or ``tanh(x/δ)`` with a boundary layer ``δ > 0``."""
    return ufunc_of(sgn_1, _F2)(x, delta)


def sgn_pow(x: Array, a: float, delta: float = 0.0) -> Array:
    """``sgn^a(x) = |x|^a sgn(x)`` (with the same optional boundary layer)."""
    return ufunc_of(sgn_pow_1, _F3)(x, a, delta)


def d_sgn(x: Array, delta: float = 0.0) -> Array:
    """Derivative of :func:`sgn` with respect to ``x`` (0 a.e. for the exact sign)."""
    return ufunc_of(d_sgn_1, _F2)(x, delta)


def d_sgn_pow(x: Array, a: float, delta: float = 0.0, floor: float = 1e-3) -> Array:
    """Derivative of :func:`sgn_pow`: ``a |x|^(a-1)`` (+ the boundary-layer term).

    ``|x|^(a-1)`` is unbounded at ``x = 0`` for ``a < 1``; ``|x|`` is floored at ``floor``
    so the derivative stays finite (a documented regularisation used only for ``φ̇``).
    """
    return ufunc_of(d_sgn_pow_1, _F4)(x, a, delta, floor)
