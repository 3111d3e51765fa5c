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

Every kernel is declared with :func:`kernel` (``numba.njit`` with this package's options):
its machine code is cached next to the module (``__pycache__``, like Python's byte code;
in numba's per-user folder where that is read-only), so the first run after an install
compiles for about 10 s and later ones load it in ~30 ms. numba stamps a cache with its own
module's source only, but a kernel inlines helpers from other modules (``_tick`` inlines
``switching.sgn_1``, ``funnel.transform_1``, …): after an edit or a ``git pull`` that changes
only a helper, the caller would load its stale machine code. So the cache of every kernel
here is stamped with the sources of all the modules that declare kernels
(:func:`source_stamp`): any change to one recompiles them all. The stamp is hooked into a
private list of numba's; where a numba release lacks it, the kernels run uncached after one
warning (:func:`_stamp_locators`). ``error_model="numpy"``: a
division by zero gives inf/NaN, as the numpy code did, never an exception.

Where numpy code needs the same function on arrays (``sgn``, ``wrap_angle``, …),
:func:`ufunc_of` builds a numpy ufunc from the kernel's own Python source: no numpy twin.

Floats: numba evaluates ``cos``, ``atanh``, ``tanh``, ``pow``, ``atan2`` with the C library
where numpy uses its own SIMD versions, so results differ from a numpy evaluation of the same
formulas in the last bits (docs/background/method.md, deviation 12).
"""

from __future__ import annotations

import functools
import hashlib
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numba
import numpy as np
from numba import njit, vectorize
from numba.core import caching

PACKAGE = Path(__file__).resolve().parents[1]  # atcr_mj/


@functools.cache
def source_stamp() -> str:
    """sha256 of every module of the package that declares kernels (its text uses
    :func:`kernel` or :func:`ufunc_of`), with their paths: the stamp of every kernel's cache."""
    digest = hashlib.sha256()
    for path in sorted(PACKAGE.rglob("*.py")):
        text = path.read_bytes()
        if path.name == "compiled.py" or b"@kernel" in text or b"ufunc_of(" in text:
            digest.update(str(path.relative_to(PACKAGE)).encode() + b"\0" + text)
    return digest.hexdigest()


class _PackageStamp:
    """A numba cache locator for this package's functions: numba's own locator, but stamped
    with :func:`source_stamp` rather than the function's own file."""

    @classmethod
    def from_function(cls, py_func: Any, py_file: str) -> Any:
        if not Path(py_file).resolve().is_relative_to(PACKAGE):
            return None  # anybody else's function: numba's locators as usual
        return super().from_function(py_func, py_file)  # type: ignore[misc]

    def get_source_stamp(self) -> str:
        return source_stamp()


def _stamp_locators() -> bool:
    """Put the package-stamped locators first in numba's list of cache locators: whether the
    kernels may cache (:data:`CACHE`).

    That list, ``numba.core.caching.CacheImpl._locator_classes``, is private (pyproject
    bounds numba to the tested minor for it). Where a numba release lacks it, or the locator
    classes it subclasses, the kernels compile without a cache (``cache=False``: correct,
    ~10 s slower a process) after one warning, rather than load machine code that may be
    stale."""
    try:
        locators = caching.CacheImpl._locator_classes
        if not isinstance(locators, list) or not hasattr(caching._CacheLocator,
                                                         "get_source_stamp"):
            raise TypeError(f"a {type(locators).__name__}, not a list of locators")

        class _InTree(_PackageStamp, caching.InTreeCacheLocator):
            pass

        class _UserWide(_PackageStamp, caching.UserWideCacheLocator):
            pass

    except (AttributeError, TypeError) as exc:
        warnings.warn(f"numba {numba.__version__}: its cache locators "
                      f"(numba.core.caching.CacheImpl._locator_classes) are missing or changed "
                      f"({exc}); the kernels compile on every run, without a cache",
                      RuntimeWarning, stacklevel=2)
        return False
    locators[:0] = [_InTree, _UserWide]
    return True


CACHE: bool = _stamp_locators()
"""Whether kernels cache their machine code (:func:`_stamp_locators`)."""


def kernel(fn: Callable | None = None, **options: Any) -> Any:
    """``numba.njit(cache=CACHE, error_model="numpy", **options)``: how every kernel of the
    package is declared (``@kernel`` or ``@kernel(inline="always")``; module docstring)."""
    options = {"cache": CACHE, "error_model": "numpy", **options}
    return njit(**options) if fn is None else njit(**options)(fn)


@kernel(inline="always")
def np_min(a: float, b: float) -> float:
    """``np.minimum`` of two floats in a kernel: a NaN propagates (Python's ``min`` drops it)."""
    return a if (a < b or a != a) else b


@kernel(inline="always")
def np_max(a: float, b: float) -> float:
    """``np.maximum`` of two floats in a kernel: a NaN propagates."""
    return a if (a > b or a != a) else b


@kernel
def all_finite(a):  # noqa: ANN001, ANN201
    """Whether every element of the 2-D array ``a`` is finite (``np.isfinite(a).all()`` in
    one call: the loop's and the plants' per-tick check)."""
    for i in range(a.shape[0]):
        for j in range(a.shape[1]):
            if not np.isfinite(a[i, j]):
                return False
    return True


@kernel
def clip_rows(u, lo, hi):  # noqa: ANN001, ANN201
    """``np.minimum(np.maximum(u, lo), hi)`` of ``u`` (N, M) with ``lo``, ``hi`` (M,), as a
    new array: numpy's float ``maximum``/``minimum`` (``a if a >= b or a is NaN else b``, so
    a NaN propagates) in one call instead of two broadcasting ufuncs."""
    out = np.empty_like(u)
    for i in range(u.shape[0]):
        for j in range(u.shape[1]):
            x, a, b = u[i, j], lo[j], hi[j]
            x = x if (x >= a or x != x) else a
            out[i, j] = x if (x <= b or x != x) else b
    return out


@functools.cache
def ufunc_of(kernel: Any, signature: str) -> np.ufunc:
    """The numpy ufunc numba builds from ``kernel`` (an ``@njit`` function) for ``signature``
    (e.g. ``"float64(float64, float64)"``), built on first use so importing a law costs
    nothing. It is numba's own ``np.ufunc`` (``.ufunc`` of the DUFunc): called without the
    DUFunc's Python-level dispatch, 0.23 µs a call at N = 1 against 0.85 µs."""
    return vectorize([signature], cache=CACHE)(kernel.py_func).ufunc
