"""How the control laws are compiled: numba kernels, one implementation each.

A law is written once, as the scalar arithmetic of one batch row (the ``*_1`` kernels, e.g.
:func:`~atcr_mj.control.funnel.transform_1`), which the kernel of each call site inlines in a
loop over the rows (:func:`~atcr_mj.control.ppc._tick`,
:func:`~atcr_mj.control.asmdob._update`, the kinematic plant's RK4). So one run (N = 1) and a
sweep (N = 1000) run the same code, a row's floats do not depend on N (batch rows stay bit
for bit equal to single runs), and a tick pays one dispatch per call site instead of one per
numpy operation (the PPC tick: ~105 µs of numpy calls → ~8 µs). Each kernel takes its
constants as one float vector and its state as one array, updated in place: numba's
dispatch costs ~0.1–0.3 µs per argument.

``cache=True`` keeps the machine code next to the module (``__pycache__``, like Python's
byte code; numba falls back to a per-user folder where that is read-only): the first run
after an install compiles for about 5 s, later ones load it in ~30 ms.

Where numpy code needs the same function on arrays (``sgn``, ``wrap_angle``, …),
:func:`ufunc_of` builds a numpy ufunc from the kernel's own Python source: no numpy twin.

Floats: numba evaluates ``cos``, ``atanh``, ``tanh``, ``pow``, ``atan2`` with the C library
where numpy uses its own SIMD versions, so results differ from a numpy evaluation of the same
formulas in the last bits (README, deviation 12).
"""

from __future__ import annotations

import functools
from typing import Any

import numpy as np
from numba import vectorize


@functools.cache
def ufunc_of(kernel: Any, signature: str) -> np.ufunc:
    """The numpy ufunc numba builds from ``kernel`` (an ``@njit`` function) for ``signature``
    (e.g. ``"float64(float64, float64)"``), built on first use so importing a law costs
    nothing. It is numba's own ``np.ufunc`` (``.ufunc`` of the DUFunc): called without the
    DUFunc's Python-level dispatch, 0.23 µs a call at N = 1 against 0.85 µs."""
    return vectorize([signature], cache=True)(kernel.py_func).ufunc
