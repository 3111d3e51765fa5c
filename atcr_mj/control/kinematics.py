"""Unicycle kinematics of the paper, eq. (1): ``q̇ = T(θ) u + d_v``.

``q = [x, y, θ]`` (world frame), ``u = [v, ω]`` and

    T(θ) = [[cos θ, 0],
            [sin θ, 0],
            [0,     1]].

All functions take batched arrays with a leading axis ``N``.
"""

from __future__ import annotations

import numpy as np

from .compiled import kernel, ufunc_of

Array = np.ndarray


@kernel(inline="always")
def wrap_1(a: float) -> float:
    """Wrap an angle to ``[-π, π)`` (the scalar kernel; :func:`wrap_angle` is its ufunc)."""
    return (a + np.pi) % (2.0 * np.pi) - np.pi


def wrap_angle(a: Array | float) -> Array:
    """Wrap angles to ``[-π, π)`` (the ufunc of :func:`wrap_1`)."""
    return ufunc_of(wrap_1, "float64(float64)")(a)


def yaw_quat(yaw: float) -> list[float]:
    """The unit quaternion ``[w, x, y, z]`` of a rotation by ``yaw`` about +z (an MjSpec
    ``quat``, a free joint's ``qpos[3:7]``)."""
    return [float(np.cos(yaw / 2)), 0.0, 0.0, float(np.sin(yaw / 2))]


def T_of(theta: Array) -> Array:
    """The input matrix ``T(θ)`` of eq. (1), shape ``(N, 3, 2)``."""
    theta = np.asarray(theta, dtype=float)
    out = np.zeros(theta.shape + (3, 2))
    out[..., 0, 0] = np.cos(theta)
    out[..., 1, 0] = np.sin(theta)
    out[..., 2, 1] = 1.0
    return out


def T_times_u(theta: Array, u: Array) -> Array:
    """``T(θ) u`` without forming ``T``: ``[v cos θ, v sin θ, ω]``, shape ``(N, 3)``."""
    v, w = u[..., 0], u[..., 1]
    vc = v * np.cos(theta)
    out = np.empty(vc.shape + (3,))
    out[..., 0], out[..., 1], out[..., 2] = vc, v * np.sin(theta), w
    return out  # written column by column: np.stack costs more than the arithmetic per tick


def unicycle_rhs(q: Array, u: Array, d: Array) -> Array:
    """Right-hand side of eq. (1): ``q̇ = T(θ) u + d_v``."""
    return T_times_u(q[..., 2], u) + d


@kernel(inline="always")
def unwrap_1(angle: float, previous: float) -> float:
    """``angle + 2πk`` closest to ``previous`` (the scalar kernel of :func:`unwrap_towards`)."""
    return previous + wrap_1(angle - previous)


def unwrap_towards(angle: Array, previous: Array | float) -> Array:
    """Return ``angle + 2πk`` closest to ``previous`` (keeps a wrapped angle continuous)."""
    return ufunc_of(unwrap_1, "float64(float64, float64)")(angle, previous)
