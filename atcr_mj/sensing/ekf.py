r"""Batched extended Kalman filter: gyro-aided wheel odometry fused with delayed lidar fixes.

State and inputs
----------------
The state of each simulation is ``s = [x, y, θ, b]``: the pose (θ unwrapped) and the gyro
bias ``b``. Its covariance is ``P`` (4×4). The inputs of the period ``(t_{k−1}, t_k]`` are
the odometric speed ``v_k = (Δs_l + Δs_r) / 2h`` from the wheel encoders and the gyro reading
``g_k``. The yaw rate comes from the gyro, ``ω = g − b``, not from the encoders: a skid-steer
must skid its wheels sideways to turn, so ``(Δs_r − Δs_l) / (track h)`` over-reads its yaw
rate by the skid factor (1.6–2.5 here, see the physics audit); gyro-aided odometry is the
standard remedy.

Prediction (unicycle, midpoint rule)
------------------------------------
With ``φ = θ + ½ h ω``::

    x⁺ = x + h v cos φ,    y⁺ = y + h v sin φ,    θ⁺ = θ + h ω,    b⁺ = b,

exact for a circular arc up to ``O(h³ ω²)``. Its Jacobian is ``F = I + E`` with the only
non-zero entries of ``E``::

    E₀₂ = −h v sin φ,  E₁₂ = h v cos φ,  E₀₃ = −½ h E₀₂,  E₁₃ = −½ h E₁₂,  E₂₃ = −h.

The errors the model leaves out are white velocity noises in the body frame — along-track
``e_v`` of density ``σ_l = √((q_v v)² + q_lat²)`` (wheel slip makes encoders over-read),
cross-track ``e_lat`` of density ``σ_t = q_lat`` (skid side-slip) and yaw rate ``e_ω`` of
density ``σ_ω = √(σ_g² + q_ω²)`` (gyro noise + scale factor) — and a bias random walk of
density ``q_b``. Over one period their means have variances ``σ²/h``; mapped through the
input Jacobians ``G_v = h [cos φ, sin φ, 0, 0]``, ``G_lat = h [−sin φ, cos φ, 0, 0]``,
``G_ω = [½ h E₀₂, ½ h E₁₂, h, 0]``::

    Q = (σ_l²/h) G_v G_vᵀ + (σ_t²/h) G_lat G_latᵀ + (σ_ω²/h) G_ω G_ωᵀ + diag(0, 0, 0, q_b² h),
    s⁺ = f(s, v, g),       P⁺ = F P Fᵀ + Q.

``F P Fᵀ`` is formed by the row operations of ``F`` (applied to the rows of ``P``, then to the
columns of ``F P``) and ``Q`` entry by entry. The arrays are stored component-major
(``P[i, j]`` is a contiguous ``(N,)`` row), so a tick is a fixed number of elementwise numpy
calls whatever ``N``, and each simulation's arithmetic is independent of the others (bit-
identical batches; a NaN row stays in its row).

Update with a pose fix
----------------------
A fix measures the pose: ``z = H s + ν``, ``H = [I₃ 0]``, ``ν ~ N(0, R)``,
``R = diag(σ_xy², σ_xy², σ_θ²)``::

    y = z − H s  (y_θ wrapped to [−π, π)),     S = H P Hᵀ + R = P[:3, :3] + R,
    K = P Hᵀ S⁻¹ = P[:, :3] S⁻¹,               s ← s + K y,
    P ← (I − K H) P (I − K H)ᵀ + K R Kᵀ          (Joseph form: stays symmetric PSD).

``S⁻¹`` is the closed-form 3×3 inverse (adjugate / determinant). The heading state is never
wrapped — only the innovation is — so ``θ̂`` stays continuous like the true θ.

Delayed fixes: roll back, update, re-propagate
----------------------------------------------
A fix stamped at tick ``k_f`` arrives at ``k_now = k_f + D``. Fusing it as if current (the
*naive* variant) compares where the robot was ``D h`` ago with where it is now, and pulls the
estimate back by ``v D h`` (5 cm at 0.6 m/s and 80 ms). The filter instead keeps a ring
buffer of the last ``M = D + 2`` ticks — the posterior ``(s_j, P_j)`` and the inputs
``u_j = (v_j, g_j)`` — and on arrival

1. rolls back to the buffered ``(s_{k_f}, P_{k_f})`` (which already holds every earlier fix),
2. applies the update there: ``(s_{k_f}, P_{k_f}) ← update(s_{k_f}, P_{k_f}, z)``,
3. re-propagates ``(s_j, P_j) = predict(s_{j−1}, P_{j−1}, u_j)`` for ``j = k_f+1 … k_now``
   with the buffered inputs, overwriting the buffer (so a later fix rolls back onto a
   history that already contains this one).

With a linear model this equals the filter that had received the fix on time (the
information is used at the instant it describes); here it is exact up to linearisation
about the re-propagated trajectory. The cost is ``D`` extra predictions per fix,
vectorised over ``N`` (all simulations share ``h`` and the fix schedule). A fix older than the
buffer is dropped (counted in :attr:`PoseEKF.dropped`); with ``M = D + 2`` this cannot happen
for fixes that arrive on schedule.
"""

from __future__ import annotations

import functools

import numpy as np

from ..control.kinematics import wrap_angle

Array = np.ndarray


def _bmm(A: Array, B: Array) -> Array:
    """Batched ``A @ B`` in component-major layout (``A`` (i, j, N), ``B`` (j, l, N)): explicit
    sums over ``j`` in a fixed order, so each simulation's arithmetic is independent of N."""
    out = A[:, 0, None, :] * B[None, 0, :, :]
    for j in range(1, A.shape[1]):
        out = out + A[:, j, None, :] * B[None, j, :, :]
    return out


def inv3(S: Array) -> Array:
    """Closed-form inverse of 3×3 matrices in component-major layout ``(3, 3, N)``."""
    a, b, c = S[0]
    d, e, f = S[1]
    g, h, i = S[2]
    A, B, C = e * i - f * h, f * g - d * i, d * h - e * g
    det = a * A + b * B + c * C
    adj = np.array([[A, c * h - b * i, b * f - c * e],
                    [B, a * i - c * g, c * d - a * f],
                    [C, b * g - a * h, a * e - b * d]])
    return adj / det


@functools.lru_cache(maxsize=16)
def _predict_consts(h: float, qw2: float, qb2: float) -> tuple[Array, Array, Array, Array]:
    """The constant ``(2, 1)`` columns of :func:`predict`: ``[½h, −½h]``, ``[−1, 1]``,
    ``[σ_ω² h, q_b² h]`` and ``[−½σ_ω² h, ½σ_ω² h]`` (read-only; built once per filter
    instead of once per tick)."""
    k = 0.5 * qw2 * h
    out = (np.array([[0.5 * h], [-0.5 * h]]), np.array([[-1.0], [1.0]]),
           np.array([[qw2 * h], [qb2 * h]]), np.array([[-k], [k]]))
    for a in out:
        a.flags.writeable = False
    return out


def predict(s: Array, P: Array, v: Array, g: Array, h: float,
            var_rates: tuple[float, float, float, float]) -> tuple[Array, Array]:
    """One prediction step ``(s, P) → (f(s, u), F P Fᵀ + Q)``.

    Component-major layout: ``s`` (4, N), ``P`` (4, 4, N), ``v``, ``g`` (N,).
    ``var_rates = (q_v², q_lat², σ_ω², q_b²)`` are the squared noise densities of the module
    docstring (``σ_ω² = σ_g² + q_ω²``). With ``E₀₂ = −h v sin φ``, ``E₁₂ = h v cos φ`` the
    entries of ``Q`` simplify to (``α = ¼ σ_ω² h²``)::

        Q₀₀ = h q_lat² + h v² (q_v² cos²φ + α sin²φ),   Q₀₁ = h v² (q_v² − α) cos φ sin φ,
        Q₁₁ = h q_lat² + h v² (q_v² sin²φ + α cos²φ),   Q₀₂ = ½ σ_ω² h E₀₂,  Q₁₂ = ½ σ_ω² h E₁₂,
        Q₂₂ = σ_ω² h,                                   Q₃₃ = q_b² h.

    Why it is written in blocks: at small ``N`` a tick costs one numpy call per operation,
    whatever the array size, so the x and y rows (and columns) of ``F`` are applied as one
    ``(2, …)`` operation each, and ``Q`` is added through strided views of the flattened
    ``P``. Each entry still sees the same IEEE operations in the same order as the
    entry-by-entry form (only ``a − b = a + (−b)`` and ``a + b = b + a`` are used), so the
    result is bit for bit that of the formulas above.
    """
    qv2, ql2, qw2, qb2 = var_rates
    n = s.shape[1]
    w = g - s[3]
    phi = s[2] + (0.5 * h) * w
    cs = np.empty((2, n))  # [cos φ, sin φ]
    np.cos(phi, out=cs[0])
    np.sin(phi, out=cs[1])
    hv = h * v
    hvcs = hv * cs  # [h v cos φ, h v sin φ]
    s_new = s.copy()
    s_new[:2] += hvcs
    s_new[2] += h * w
    # F = I + E: rows x, y get k3 ⊗ P₃ + k2 ⊗ P₂ with k3 = [E₀₃, E₁₃] = [½h·hvs, −½h·hvc],
    # k2 = [E₀₂, E₁₂] = [−hvs, hvc]; row θ gets E₂₃ P₃ = −h P₃
    sc = hvcs[::-1]  # [hvs, hvc]
    half_pm, minus_plus, q_diag, q_theta = _predict_consts(h, qw2, qb2)
    k3 = (sc * half_pm)[:, None]
    k2 = (sc * minus_plus)[:, None]
    A = P.copy()  # A = F P: row operations
    A[:2] += k3 * P[3] + k2 * P[2]
    A[2] -= h * P[3]
    Pn = A.copy()  # F P Fᵀ = A Fᵀ: the same operations on the columns
    Pn[:, :2] += k3.transpose(1, 0, 2) * A[:, 3:4] + k2.transpose(1, 0, 2) * A[:, 2:3]
    Pn[:, 2] -= h * A[:, 3]
    alpha = 0.25 * qw2 * h * h
    v2h = hv * v
    sq = cs * cs  # [cos²φ, sin²φ]
    flat = Pn.reshape(16, n)  # a view: flat[4 i + j] is P[i, j]
    flat[0:6:5] += h * ql2 + v2h * (qv2 * sq + alpha * sq[::-1])  # Q₀₀, Q₁₁
    flat[1:5:3] += ((qv2 - alpha) * v2h) * (cs[0] * cs[1])  # Q₀₁ = Q₁₀
    qt = sc * q_theta  # [Q₀₂, Q₁₂]
    flat[2:7:4] += qt
    flat[8:10] += qt  # Q₂₀, Q₂₁
    flat[10::5] += q_diag  # Q₂₂, Q₃₃
    return s_new, Pn


def pose_update(s: Array, P: Array, z: Array, r_diag: Array) -> tuple[Array, Array]:
    """Kalman update with a full-pose fix (Joseph form, wrapped heading, re-symmetrised).

    Component-major layout: ``s`` (4, N), ``P`` (4, 4, N), ``z`` (3, N), ``r_diag`` (3,).
    """
    S = P[:3, :3].copy()
    S[0, 0] += r_diag[0]
    S[1, 1] += r_diag[1]
    S[2, 2] += r_diag[2]
    K = _bmm(P[:, :3], inv3(S))  # (4, 3, N)
    y = z - s[:3]
    y[2] = wrap_angle(y[2])
    s_new = s + K[:, 0] * y[0] + K[:, 1] * y[1] + K[:, 2] * y[2]
    A = np.zeros_like(P)
    A[:, :3] = -K
    A[0, 0] += 1.0
    A[1, 1] += 1.0
    A[2, 2] += 1.0
    A[3, 3] += 1.0
    Kt = K.transpose(1, 0, 2)
    Pn = _bmm(_bmm(A, P), A.transpose(1, 0, 2)) + _bmm(K * r_diag[None, :, None], Kt)
    return s_new, 0.5 * (Pn + Pn.transpose(1, 0, 2))


def nees(err: Array, P: Array) -> Array:
    """Normalised estimation error squared ``eᵀ P⁻¹ e`` per row (``err`` (N, d), ``P`` (N, d, d)).

    Wrap the heading component of ``err`` before calling.
    """
    return np.einsum("ni,ni->n", err, np.linalg.solve(P, err[..., None])[..., 0])


class PoseEKF:
    """Batched EKF of the module docstring with a ring buffer for delayed fixes.

    Internally component-major (``s`` (4, N), ``P`` (4, 4, N)): every operation is then an
    elementwise op on contiguous ``(N,)`` rows. The accessors return the usual ``(N, …)``.
    """

    def __init__(self, n: int, h: float, *, q_v: float, q_lat: float, sigma_omega: float,
                 q_bias: float, fix_sigma: tuple[float, float, float], delay: int,
                 delayed: str = "repropagate") -> None:
        self.n, self.h = int(n), float(h)
        self.delay = int(delay)
        self.delayed = delayed
        self.M = self.delay + 2
        self._var = (q_v * q_v, q_lat * q_lat, sigma_omega * sigma_omega, q_bias * q_bias)
        self._r = np.array([fix_sigma[0] ** 2, fix_sigma[1] ** 2, fix_sigma[2] ** 2])
        self.k = -1
        self.dropped = 0

    def reset(self, k0: int, s0: Array, P0: Array) -> None:
        """Start at tick ``k0`` with mean ``s0`` ``(N, 4)`` and covariance ``P0`` ``(N, 4, 4)``."""
        M, n = self.M, self.n
        # ring buffers of component-major arrays: slot j % M holds tick j (lists, so that
        # storing a step rebinds a reference instead of copying)
        self._s: list[Array] = [np.zeros((4, n))] * M
        self._P: list[Array] = [np.zeros((4, 4, n))] * M
        self._u: list[tuple[Array, Array]] = [(np.zeros(n), np.zeros(n))] * M
        self.k0 = self.k = int(k0)
        self._s[self.k % M] = np.ascontiguousarray(np.asarray(s0, dtype=float).T)
        self._P[self.k % M] = np.ascontiguousarray(
            np.asarray(P0, dtype=float).transpose(1, 2, 0))
        self.dropped = 0

    @property
    def mean(self) -> Array:
        """Current state mean ``[x, y, θ, b]``, ``(N, 4)`` (a copy)."""
        return self._s[self.k % self.M].T.copy()

    @property
    def cov(self) -> Array:
        """Current covariance, ``(N, 4, 4)`` (a copy)."""
        return self._P[self.k % self.M].transpose(2, 0, 1).copy()

    def pose(self) -> Array:
        """Current pose mean ``[x, y, θ]``, ``(N, 3)`` (a copy)."""
        return self._s[self.k % self.M][:3].T.copy()

    def pose_cov(self) -> Array:
        """Current pose covariance, ``(N, 3, 3)`` (a copy)."""
        return self._P[self.k % self.M][:3, :3].transpose(2, 0, 1).copy()

    def predict(self, v: Array, g: Array) -> None:
        """Advance one tick with the period's odometric speed ``v`` and gyro reading ``g``."""
        M, j = self.M, self.k + 1
        self._u[j % M] = (np.array(v, dtype=float), np.array(g, dtype=float))
        self._s[j % M], self._P[j % M] = predict(
            self._s[self.k % M], self._P[self.k % M], v, g, self.h, self._var)
        self.k = j

    def fuse(self, k_fix: int, z: Array) -> bool:
        """Fuse a pose fix ``z`` ``(N, 3)`` stamped at tick ``k_fix`` (see the module
        docstring). Returns ``False`` if it was too old for the buffer (dropped)."""
        M = self.M
        z = np.asarray(z, dtype=float).T
        if self.delayed == "naive":
            i = self.k % M
            self._s[i], self._P[i] = pose_update(self._s[i], self._P[i], z, self._r)
            return True
        if not (self.k0 <= k_fix <= self.k and self.k - k_fix < M):
            self.dropped += 1
            return False
        i = k_fix % M
        self._s[i], self._P[i] = pose_update(self._s[i], self._P[i], z, self._r)
        for j in range(k_fix + 1, self.k + 1):
            u = self._u[j % M]
            self._s[j % M], self._P[j % M] = predict(
                self._s[(j - 1) % M], self._P[(j - 1) % M], u[0], u[1], self.h, self._var)
        return True


def initial_covariance(n: int, sigma_xy: float, sigma_theta: float,
                       sigma_bias: float) -> Array:
    """``diag(σ_xy², σ_xy², σ_θ², σ_b²)`` for ``n`` simulations, ``(n, 4, 4)``."""
    d = np.array([sigma_xy**2, sigma_xy**2, sigma_theta**2, sigma_bias**2])
    return np.broadcast_to(np.diag(d), (n, 4, 4)).copy()


__all__ = ["PoseEKF", "predict", "pose_update", "inv3", "nees", "initial_covariance"]
