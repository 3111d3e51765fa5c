"""Linear extended state observer (ESO), the paper's comparison observer (Sec. IV).

The paper gives no ESO design (the paper gives none). This is the standard bandwidth-
parametrised linear ESO (Gao, 2003) applied channel by channel to eq. (1)::

    q̂̇ = T(θ) u + d̂ + β1 (q − q̂),     d̂̇ = β2 (q − q̂),     β1 = 2 ω_o,  β2 = ω_o²,

i.e. both observer poles at ``−ω_o``. The default ``ω_o = 50 rad/s`` equals the bandwidth
``1/λ0`` of the ASMDOB's filter, so the two are compared at the same bandwidth. It is
discretised exactly (zero-order hold on ``T u`` and ``q``), so it is stable for any ``ω_o h``.
The heading innovation ``θ − θ̂`` is wrapped.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..checks import positive
from .discrete import zoh
from .kinematics import T_times_u, wrap_angle

Array = np.ndarray


@dataclass
class ESOConfig:
    omega_o: float = field(default=50.0, metadata={"help": "ESO bandwidth omega_o > 0 (rad/s)"})

    def __post_init__(self) -> None:
        self.check()

    def check(self, prefix: str = "eso.") -> None:
        positive(prefix + "omega_o", self.omega_o)


class ESO:
    """Batched linear ESO advanced at the control period ``h``."""

    name = "eso"

    def __init__(self, cfg: ESOConfig, h: float) -> None:
        self.cfg = cfg
        self.h = float(h)
        w = cfg.omega_o
        b1, b2 = 2.0 * w, w * w
        A = np.array([[-b1, 1.0], [-b2, 0.0]])
        B = np.array([[1.0, b1], [0.0, b2]])  # inputs [ (T u)_i, q_i ]
        self.Ad, self.Bd = zoh(A, B, h)
        self.b2 = b2

    def reset(self, q0: Array) -> None:
        self.q_hat = q0.astype(float).copy()
        self.d_hat = np.zeros_like(self.q_hat)
        self._q_prev = q0.astype(float).copy()
        self._theta = q0[:, 2].astype(float).copy()
        self._started = False

    def update(self, q: Array, u_applied: Array) -> tuple[Array, Array]:
        if self._started:
            Tu = T_times_u(self._theta, u_applied)
            qp = self._q_prev.copy()
            # keep the heading innovation continuous: express q̂_θ next to the measured θ
            qh = self.q_hat.copy()
            qh[:, 2] = qp[:, 2] + wrap_angle(qh[:, 2] - qp[:, 2])
            Ad, Bd = self.Ad, self.Bd
            new_q = Ad[0, 0] * qh + Ad[0, 1] * self.d_hat + Bd[0, 0] * Tu + Bd[0, 1] * qp
            new_d = Ad[1, 0] * qh + Ad[1, 1] * self.d_hat + Bd[1, 0] * Tu + Bd[1, 1] * qp
            self.q_hat, self.d_hat = new_q, new_d
        self._q_prev = q.astype(float).copy()
        self._theta = q[:, 2].astype(float).copy()
        self._started = True
        innov = q - self.q_hat
        innov[:, 2] = wrap_angle(innov[:, 2])
        return self.d_hat.copy(), self.b2 * innov
