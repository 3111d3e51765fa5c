"""Measurement models: wheel encoders, a yaw gyro and delayed lidar pose fixes.

They turn the ground truth of tick ``k`` (``t_k = k h``) into what the robot's computer
reads, batched over ``N`` simulations.

**Encoders.** Wheel ``i`` (the robot's wheel order, the ATCR's fl, fr, rl, rr; the truth's
``wheel_left`` says which are on the left, default fl, rl) reports the integer count
``c_i = ⌊φ_i · cpr / 2π⌋`` of its absolute angle ``φ_i``. Over the period a side travels
the mean of its wheels, ``Δs_side = r · (2π / cpr) · mean(Δc_i)`` (the ATCR:
``½ (Δc_front + Δc_rear)``; a differential drive: its one wheel), and the odometric speed is

    v_k = (Δs_l + Δs_r) / (2h).

Slip is not modelled here: it is in the truth (a wheel that spins turns, the robot does not
move), so the encoders over-read exactly as real ones do. Quantisation error does not
accumulate (the count is absolute); it is at most one count (``2π r / cpr``) per wheel.

**Gyro.** The body-z rate averaged over the period, plus a constant turn-on bias ``b`` and
white noise of density ``σ_g`` (rad/s/√Hz)::

    g_k = ½ (ω_{k−1} + ω_k) + b + σ_g / √h · n_k,     n_k ~ N(0, 1),   b ~ N(0, gyro_bias²).

The mean of white noise of density ``σ_g`` over a window ``h`` has variance ``σ_g² / h``
(an integrating, anti-aliased output, as a MEMS gyro's digital low-pass at an output rate
above ``1/h`` delivers); the signal part is the trapezoidal mean of the sampled true rate.

**Pose fixes.** A lidar localiser matches each scan to a prior map. Fix ``j`` is stamped at
tick ``k_j = round(j / (f h))`` (rate ``f``); it measures

    z_j = q(t_{k_j}) + N(0, diag(σ_xy², σ_xy², σ_θ²)),    z_θ wrapped to [−π, π),

and reaches the estimator ``D = round(latency / h)`` ticks later, carrying its stamp.

**Random numbers.** Simulation ``i`` owns ``numpy.random.default_rng(seeds[i])``: first the
bias (one draw at reset), then, as they run out, blocks of ``GYRO_BLOCK`` gyro normals and of
``FIX_BLOCK`` × 3 fix normals. When a block is drawn depends only on the tick count and the
fix schedule (shared by the batch), so the draws of simulation ``i`` depend on nothing but its
seed: row ``i`` is bit-identical whether it runs alone or in a batch. The generators are
looped over once per block, not per tick.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from ..control.kinematics import wrap_angle
from .config import SensingConfig

Array = np.ndarray

GYRO_BLOCK = 1024
"""Ticks of gyro noise drawn per generator at a time (fixed: it must not depend on N)."""
FIX_BLOCK = 64
"""Fixes' worth of noise drawn per generator at a time."""


def encoder_counts(wheel_angle: Array, cpr: int) -> Array:
    """Absolute quadrature counts ``⌊φ · cpr / 2π⌋`` (float array of integers, shape of input).

    Kept in float64 (exact up to 2⁵³ counts) so that a NaN row stays NaN instead of becoming
    an arbitrary integer.
    """
    return np.floor(np.asarray(wheel_angle, dtype=float) * (cpr / (2.0 * math.pi)))


ATCR_LEFT: tuple[bool, ...] = (True, False, True, False)
"""Which wheels of the ATCR (fl, fr, rl, rr) are on the left."""


def side_distances(dcounts: Array, cpr: int, radius: float,
                   left: tuple[bool, ...] | Array = ATCR_LEFT) -> tuple[Array, Array]:
    """``(Δs_l, Δs_r)`` [m] from count increments ``(N, W)``; ``left`` marks the left wheels
    (default: the ATCR's fl, fr, rl, rr). Each side travels the mean of its wheels."""
    step = 2.0 * math.pi * radius / cpr
    sides = []
    for cols in _side_columns(tuple(bool(x) for x in left)):
        sides.append((step / len(cols)) * dcounts[:, cols].sum(axis=1))
    return sides[0], sides[1]


@functools.lru_cache(maxsize=16)
def _side_columns(left: tuple[bool, ...]) -> tuple[Array, Array]:
    """The wheel columns of the left and of the right side (kept: asked for every tick)."""
    is_left = np.asarray(left, dtype=bool)
    return np.flatnonzero(is_left), np.flatnonzero(~is_left)


def fix_tick(j: int, fix_rate_hz: float, h: float) -> int:
    """Control tick of fix ``j``: ``round(j / (f h))``."""
    return int(math.floor(j / (fix_rate_hz * h) + 0.5))


@dataclass
class Readings:
    """What the robot reads at one tick. ``v`` and ``gyro`` are ``None`` at the first tick
    after a reset (no period has elapsed); ``fix`` is ``None`` unless a scan is stamped now."""

    k: int
    v: Array | None
    gyro: Array | None
    fix: Array | None


class Sensors:
    """Batched encoders + gyro + lidar fixes, one random generator per simulation."""

    def __init__(self, cfg: SensingConfig, h: float, wheel_radius: float,
                 seeds: list[int]) -> None:
        self.cfg = cfg
        self.h = float(h)
        self.r = float(wheel_radius)
        self.seeds = [int(s) for s in seeds]
        self.n = len(self.seeds)
        self.delay = int(math.floor(cfg.fix_latency / self.h + 0.5))
        self._gyro_std = cfg.gyro_noise_density / math.sqrt(self.h)
        self._fix_std = np.array([cfg.fix_sigma_xy, cfg.fix_sigma_xy, cfg.fix_sigma_theta])

    def reset(self) -> None:
        """New generators from the seeds (a reset replays the same noise), new bias."""
        self._rngs = [np.random.default_rng(s) for s in self.seeds]
        self.bias = self.cfg.gyro_bias * np.array([g.standard_normal() for g in self._rngs])
        self._gyro_block = np.empty((self.n, GYRO_BLOCK))
        self._fix_block = np.empty((self.n, FIX_BLOCK, 3))
        self._calls = 0
        self._fixes = 0
        self._counts: Array | None = None
        self._rate: Array | None = None
        self._next_fix = 0

    def _gyro_noise(self) -> Array:
        """This tick's standard normals of the gyro, ``(N,)``."""
        self._calls += 1
        return _next_normals(self._rngs, self._gyro_block, self._calls - 1)

    def _fix_noise(self) -> Array:
        """This fix's standard normals, ``(N, 3)``."""
        self._fixes += 1
        return _next_normals(self._rngs, self._fix_block, self._fixes - 1)

    def measure(self, k: int, truth: dict[str, Array]) -> Readings:
        """Readings at tick ``k`` from ``truth`` (``q`` (N,3), ``yaw_rate`` (N,),
        ``wheel_angle`` (N,W), optionally ``wheel_left`` (W,): the left wheels, default the
        ATCR's). Call once per tick, ticks consecutive after a reset."""
        n_gyro = self._gyro_noise()
        counts = encoder_counts(truth["wheel_angle"], self.cfg.encoder_cpr)
        rate = np.array(truth["yaw_rate"], dtype=float)  # kept for the next tick: copy
        v = gyro = None
        if self._counts is not None:
            ds_l, ds_r = side_distances(counts - self._counts, self.cfg.encoder_cpr, self.r,
                                        truth.get("wheel_left", ATCR_LEFT))
            v = (ds_l + ds_r) / (2.0 * self.h)
            gyro = 0.5 * (self._rate + rate) + self.bias + self._gyro_std * n_gyro
        self._counts, self._rate = counts, rate
        fix = None
        f, h = self.cfg.fix_rate_hz, self.h
        while fix_tick(self._next_fix, f, h) < k:  # first call after a reset at k > 0
            self._next_fix += 1
        if fix_tick(self._next_fix, f, h) == k:
            self._next_fix += 1
            fix = np.asarray(truth["q"], dtype=float) + self._fix_std * self._fix_noise()
            fix[:, 2] = wrap_angle(fix[:, 2])
        return Readings(k, v, gyro, fix)


def _next_normals(rngs: list[np.random.Generator], block: Array, count: int) -> Array:
    """Standard normals number ``count`` of each row: the block ``(N, B, …)`` is refilled,
    one generator per row, every ``B`` draws (``block[:, count % B]``)."""
    j = count % block.shape[1]
    if j == 0:
        for g, out in zip(rngs, block, strict=True):
            g.standard_normal(out=out)
    return block[:, j]
