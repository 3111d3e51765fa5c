"""Discrete-time forms used at the control period ``h`` (paper notes, item 10).

Linear parts are discretised exactly under zero-order hold, so a decay ``ẋ = −λ(x − w)``
becomes ``x⁺ = e^{−λh} x + (1 − e^{−λh}) w``, stable for every ``λh > 0`` (explicit Euler would
need ``λh < 2`` and ``λh ≪ 1`` to be smooth). Nonlinear terms (sign functions) are held over
the period. :func:`zoh` gives ``(A_d, B_d)`` of a linear system by the matrix exponential of
the augmented matrix ``[[A, B], [0, 0]]``.
"""

from __future__ import annotations

import numpy as np

Array = np.ndarray


def decay(lam: float, h: float) -> float:
    """``e^{−λh}``, the exact one-step factor of ``ẋ = −λ x``."""
    return float(np.exp(-lam * h))


def expm(M: Array) -> Array:
    """Matrix exponential by scaling and squaring with a 20-term Taylor series."""
    norm = np.linalg.norm(M, ord=np.inf)
    s = max(0, int(np.ceil(np.log2(norm))) + 1) if norm > 0.5 else 0
    A = M / 2.0**s
    E = np.eye(M.shape[0])
    term = np.eye(M.shape[0])
    for k in range(1, 20):
        term = term @ A / k
        E = E + term
    for _ in range(s):
        E = E @ E
    return E


def zoh(A: Array, B: Array, h: float) -> tuple[Array, Array]:
    """Exact zero-order-hold discretisation: ``x⁺ = A_d x + B_d u``."""
    n, m = B.shape
    M = np.zeros((n + m, n + m))
    M[:n, :n] = A
    M[:n, n:] = B
    E = expm(M * h)
    return E[:n, :n], E[:n, n:]
