"""Injected velocity disturbances ``d_v(t)`` of eq. (1), shape ``(N, 3)`` = ``[d_vx, d_vy, d_ω]``.

A :class:`Disturbance` is a sum of components, each optional:

* ``paper`` — Sec. IV: ``d_v1 = 0.5 sin t``, ``d_v2 = 0.5 cos t + 0.1 cos(t + π/2)``,
  ``d_v3 = 0.1``;
* ``constant`` — a constant 3-vector;
* ``sines`` — rows ``[channel, amplitude, ω (rad/s), phase]`` adding ``a sin(ωt + φ)``;
* ``step`` — ``step_value`` added from ``step_time`` on;
* ``noise`` — seeded band-limited Gaussian noise: white noise on a 1 ms grid, low-passed
  to ``noise_band_hz`` by zeroing its FFT above the band, scaled to ``noise_std`` per
  channel, and linearly interpolated in time. Row ``i`` of a batch uses ``seed + i``.

In physics runs the disturbance is not injected: the plant (slip, tow load) makes it.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..checks import nonneg, positive, rows
from ..errors import ConfigError

Array = np.ndarray


def paper_disturbance(t: Array | float) -> Array:
    """The paper's disturbance set (Sec. IV), shape ``t.shape + (3,)``."""
    t = np.asarray(t, dtype=float)
    return np.stack(
        [0.5 * np.sin(t), 0.5 * np.cos(t) + 0.1 * np.cos(t + np.pi / 2), np.full_like(t, 0.1)],
        axis=-1,
    )


@dataclass
class DisturbanceConfig:
    """Injected disturbance (kinematic engine). Components are summed."""

    paper: bool = field(default=True, metadata={"help": "include the paper's set (Sec. IV)"})
    constant: tuple[float, float, float] = field(
        default=(0.0, 0.0, 0.0), metadata={"help": "constant [d_vx, d_vy, d_w]"}
    )
    sines: list[list[float]] = field(
        default_factory=list,
        metadata={"help": "rows [channel 0-2, amplitude, omega rad/s, phase rad]"},
    )
    step_time: float = field(default=-1.0, metadata={"help": "step time in s (<0: none)"})
    step_value: tuple[float, float, float] = field(
        default=(0.0, 0.0, 0.0), metadata={"help": "step added from step_time on"}
    )
    noise_std: tuple[float, float, float] = field(
        default=(0.0, 0.0, 0.0), metadata={"help": "band-limited noise std per channel"}
    )
    noise_band_hz: float = field(default=2.0, metadata={"help": "noise bandwidth in Hz"})

    def __post_init__(self) -> None:
        self.check()

    def check(self, prefix: str = "disturbance.") -> None:
        rows(prefix + "sines", self.sines, 4, "[channel, amplitude, omega, phase]")
        for i, row in enumerate(self.sines):
            if row[0] not in (0, 1, 2):
                raise ConfigError(prefix + "sines", f"row {i}: channel must be 0, 1 or 2, "
                                  f"got {row[0]:g}")
        for i, s in enumerate(self.noise_std):
            nonneg(prefix + "noise_std", s, f" per channel (channel {i})")
        positive(prefix + "noise_band_hz", self.noise_band_hz, " Hz")


class Disturbance:
    """Evaluate ``d_v(t)`` for a batch of ``n`` runs sharing one config."""

    def __init__(self, cfg: DisturbanceConfig, n: int = 1, seed: int = 0, duration: float = 10.0):
        self.cfg = cfg
        self.n = n
        self._sines = np.asarray(cfg.sines, dtype=float).reshape(-1, 4)
        self._noise = None
        if any(s > 0 for s in cfg.noise_std):
            self._dt = 1e-3
            m = int(np.ceil(duration / self._dt)) + 2
            noise = np.empty((n, m, 3))
            freqs = np.fft.rfftfreq(m, self._dt)
            for i in range(n):
                w = np.random.default_rng(seed + i).standard_normal((m, 3))
                W = np.fft.rfft(w, axis=0)
                W[freqs > cfg.noise_band_hz] = 0.0
                x = np.fft.irfft(W, n=m, axis=0)
                std = x.std(axis=0)
                noise[i] = x / np.where(std > 0, std, 1.0) * np.asarray(cfg.noise_std)
            self._noise = noise

    def __call__(self, t: float) -> Array:
        """``d_v(t)`` for every run of the batch, shape (N, 3)."""
        return self.at(np.array([t]))[0]

    def at(self, ts: Array) -> Array:
        """``d_v`` at the times ``ts`` (M,), shape (M, N, 3)."""
        cfg = self.cfg
        ts = np.asarray(ts, dtype=float)
        d = np.zeros((len(ts), 3))
        if cfg.paper:
            d += paper_disturbance(ts)
        d += np.asarray(cfg.constant, dtype=float)
        for ch, amp, om, ph in self._sines:
            d[:, int(ch)] += amp * np.sin(om * ts + ph)
        if cfg.step_time >= 0:
            d += (ts >= cfg.step_time)[:, None] * np.asarray(cfg.step_value, dtype=float)
        out = np.repeat(d[:, None, :], self.n, axis=1)
        if self._noise is not None:
            x = ts / self._dt
            k = np.clip(np.floor(x).astype(int), 0, self._noise.shape[1] - 2)
            f = (x - k)[:, None, None]
            out += (1 - f) * self._noise[:, k].transpose(1, 0, 2) + f * self._noise[
                :, k + 1
            ].transpose(1, 0, 2)
        return out
