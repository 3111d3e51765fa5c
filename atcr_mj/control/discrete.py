"""Discrete-time forms used at the control period ``h`` (the paper is in continuous time).

Linear parts are discretised exactly under zero-order hold, so a decay ``ẋ = −λ(x − w)``
becomes ``x⁺ = e^{−λh} x + (1 − e^{−λh}) w``, stable for every ``λh > 0`` (explicit Euler would
need ``λh < 2`` and ``λh ≪ 1`` to be smooth). Nonlinear terms (sign functions) are held over
the period. :func:`zoh` gives ``(A_d, B_d)`` of a linear system by the matrix exponential
(``scipy.linalg.expm``) of the augmented matrix ``[[A, B], [0, 0]]``.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import expm

Array = np.ndarray


def decay(lam: float, h: float) -> float:
    """``e^{−λh}``, the exact one-step factor of ``ẋ = −λ x``."""
    return float(np.exp(-lam * h))


def zoh(A: Array, B: Array, h: float) -> tuple[Array, Array]:
    """Exact zero-order-hold discretisation: ``x⁺ = A_d x + B_d u``."""
    n, m = B.shape
    M = np.zeros((n + m, n + m))
    M[:n, :n] = A
    M[:n, n:] = B
    E = expm(M * h)
    return E[:n, :n], E[:n, n:]
