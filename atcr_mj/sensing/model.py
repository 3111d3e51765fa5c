"""The sensing model the closed loop calls once per control tick.

``Sensing.update(k, truth)`` turns the plant's ground truth at ``t_k = k h`` into the pose
estimate ``q̂_k`` the controller and the observer see:

* ``mode = "perfect"``: ``q̂ = q`` (no random draws, zero covariance);
* ``mode = "realistic"``: the sensors of :mod:`atcr_mj.sensing.sensors` (encoders, gyro,
  lidar fixes ``fix_latency`` late) fused by the EKF of :mod:`atcr_mj.sensing.ekf`.

The EKF starts at the true initial pose (the robot leaves a surveyed docking pose) with
``P₀ = diag(init_sigma_xy², init_sigma_xy², init_sigma_theta², gyro_bias²)`` and ``b̂ = 0``.
The first ``update`` after :meth:`Sensing.reset` sets the encoder and gyro baselines (no
period has elapsed) and returns that initial estimate; after that the ticks must be
consecutive. Per tick: the sensors' kernel and one prediction kernel, and on fix arrivals
(every ``1/(f h)`` ticks) one more for the update at the fix's stamp plus ``D`` re-propagated
predictions; each a loop over the ``N`` simulations.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from ..errors import ConfigError
from .config import SensingConfig
from .ekf import PoseEKF, initial_covariance
from .sensors import Sensors

Array = np.ndarray


class Sensing:
    """Batched sensing + state estimation for ``len(seeds)`` simulations."""

    def __init__(self, cfg: SensingConfig, h: float, wheel_radius: float,
                 seeds: list[int]) -> None:
        cfg.check()
        if not (math.isfinite(h) and h > 0.0):
            raise ConfigError("h", f"control period must be a finite number > 0 s, got {h!r}")
        self.cfg, self.h, self.n = cfg, float(h), len(seeds)
        self.perfect = cfg.mode == "perfect"
        if self.n < 1:
            raise ValueError("Sensing needs at least one seed (one per simulation)")
        if not self.perfect:
            if not (math.isfinite(wheel_radius) and wheel_radius > 0.0):
                raise ConfigError("sensing.mode", "'realistic' needs a plant with wheels "
                                  f"(wheel radius > 0 m, got {wheel_radius!r}); allowed "
                                  "otherwise: perfect")
            if cfg.fix_rate_hz * self.h > 1.0:
                raise ConfigError("sensing.fix_rate_hz", f"must be <= the control rate "
                                  f"1/h = {1.0 / self.h:g} Hz, got {cfg.fix_rate_hz!r}")
            self.sensors = Sensors(cfg, self.h, wheel_radius, seeds)
            self.ekf = PoseEKF(
                self.n, self.h, q_v=cfg.q_v, q_lat=cfg.q_lat,
                sigma_omega=math.hypot(cfg.gyro_noise_density, cfg.q_omega),
                q_bias=cfg.q_bias,
                fix_sigma=(cfg.fix_sigma_xy, cfg.fix_sigma_xy, cfg.fix_sigma_theta),
                delay=self.sensors.delay, delayed=cfg.delayed,
            )
        self._cov = np.zeros((self.n, 3, 3))

    def reset(self, q0: Array) -> None:
        """Start a run at the true initial pose ``q0`` ``(N, 3)``."""
        q0 = np.asarray(q0, dtype=float)
        if q0.shape != (self.n, 3):
            raise ValueError(f"q0 must have shape ({self.n}, 3), got {q0.shape}")
        self._q0 = q0.copy()
        self._k: int | None = None
        self._q_est = q0.copy()
        if self.perfect:
            self._cov = np.zeros((self.n, 3, 3))
            return
        self.sensors.reset()
        self._pending: deque[tuple[int, Array]] = deque()
        c = self.cfg
        self._P0 = initial_covariance(self.n, c.init_sigma_xy, c.init_sigma_theta, c.gyro_bias)
        self._cov = self._P0[:, :3, :3].copy()

    def update(self, k: int, truth: dict[str, Array]) -> Array:
        """The pose estimate ``q̂`` ``(N, 3)`` at tick ``k`` (θ continuous, like the truth)."""
        if self.perfect:
            return np.array(truth["q"], dtype=float)
        if self._k is not None and k == self._k:  # repeated call: same answer, no new draws
            return self._q_est.copy()
        if self._k is not None and k != self._k + 1:
            raise ValueError(f"Sensing.update: tick {k} after {self._k}; ticks must be "
                             "consecutive after a reset")
        # compiled kernels: a NaN row stays in its row without numpy's warnings
        r = self.sensors.measure(k, truth)
        if self._k is None:
            s0 = np.zeros((self.n, 4))
            s0[:, :3] = self._q0
            self.ekf.reset(k, s0, self._P0)
        else:
            assert r.v is not None and r.gyro is not None  # not the first tick
            self.ekf.predict(r.v, r.gyro)
        self._k = k
        if r.fix is not None:
            self._pending.append((k, r.fix))
        D = self.sensors.delay
        while self._pending and self._pending[0][0] + D <= k:
            k_fix, z = self._pending.popleft()
            self.ekf.fuse(k_fix, z)
        self._q_est = self.ekf.pose()
        return self._q_est.copy()

    @property
    def covariance(self) -> Array:
        """``(N, 3, 3)`` pose covariance of the last estimate (zeros in perfect mode)."""
        if self.perfect or self._k is None:
            return self._cov.copy()
        return self.ekf.pose_cov()

    @property
    def state(self) -> Array:
        """``(N, 4)`` last EKF mean ``[x, y, θ, b_g]`` (``[q, 0]`` in perfect mode)."""
        if self.perfect or self._k is None:
            out = np.zeros((self.n, 4))
            out[:, :3] = self._q_est
            return out
        return self.ekf.mean

    @property
    def state_covariance(self) -> Array:
        """``(N, 4, 4)`` last EKF covariance (zeros in perfect mode)."""
        if self.perfect:
            return np.zeros((self.n, 4, 4))
        if self._k is None:
            return self._P0.copy()
        return self.ekf.cov
