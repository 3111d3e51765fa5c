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
    """Evaluate ``d_v(t)`` for a batch of ``n`` runs, each with its own config.

    ``Disturbance(cfg, n, seed)`` gives ``n`` runs of one config (noise seeds ``seed + i``);
    :meth:`stacked` gives one config per run. Every component is vectorised over the runs
    (paper set, constant, sines padded with zero-amplitude rows, step) and added in this
    order, then the band-limited noise, so a run's values are bit-identical whether it is
    evaluated alone or in a batch.
    """

    def __init__(self, cfg: DisturbanceConfig, n: int = 1, seed: int = 0, duration: float = 10.0):
        self._setup([cfg] * n, [seed + i for i in range(n)], duration)

    @classmethod
    def stacked(cls, cfgs: list[DisturbanceConfig], seeds: list[int], duration: float
                ) -> Disturbance:
        """One config and noise seed per run."""
        d = cls.__new__(cls)
        d._setup(list(cfgs), list(seeds), duration)
        return d

    def _setup(self, cfgs: list[DisturbanceConfig], seeds: list[int], duration: float) -> None:
        self.n = n = len(cfgs)
        self.paper = np.array([c.paper for c in cfgs], dtype=bool)
        self.const = np.array([c.constant for c in cfgs], dtype=float)
        rows = max((len(c.sines) for c in cfgs), default=0)
        self.sines = np.zeros((rows, n, 4))  # [channel, amplitude, omega, phase] per run
        for j, c in enumerate(cfgs):
            for i, row in enumerate(c.sines):
                self.sines[i, j] = row
        self.onehot = np.zeros((rows, n, 3))
        for i in range(rows):
            self.onehot[i, np.arange(n), self.sines[i, :, 0].astype(int)] = 1.0
        self.step_t = np.array([c.step_time for c in cfgs], dtype=float)
        self.step_v = np.array([c.step_value for c in cfgs], dtype=float)
        self._noise = None
        if any(s > 0 for c in cfgs for s in c.noise_std):
            self._dt = 1e-3
            m = int(np.ceil(duration / self._dt)) + 2
            noise = np.zeros((n, m, 3))
            freqs = np.fft.rfftfreq(m, self._dt)
            for i, (c, seed) in enumerate(zip(cfgs, seeds, strict=True)):
                if not any(s > 0 for s in c.noise_std):
                    continue
                w = np.random.default_rng(seed).standard_normal((m, 3))
                W = np.fft.rfft(w, axis=0)
                W[freqs > c.noise_band_hz] = 0.0
                x = np.fft.irfft(W, n=m, axis=0)
                std = x.std(axis=0)
                noise[i] = x / np.where(std > 0, std, 1.0) * np.asarray(c.noise_std)
            self._noise = noise

    def __call__(self, t: float) -> Array:
        """``d_v(t)`` for every run of the batch, shape (N, 3)."""
        return self.at(np.array([t]))[0]

    def at(self, ts: Array) -> Array:
        """``d_v`` at the times ``ts`` (M,), shape (M, N, 3)."""
        ts = np.asarray(ts, dtype=float)
        d = np.zeros((len(ts), self.n, 3))
        if self.paper.any():
            d += paper_disturbance(ts)[:, None, :] * self.paper[None, :, None]
        d += self.const[None]
        for s, oh in zip(self.sines, self.onehot, strict=True):
            d += (s[:, 1] * np.sin(s[:, 2] * ts[:, None] + s[:, 3]))[:, :, None] * oh[None]
        on = (self.step_t >= 0)[None, :] & (ts[:, None] >= self.step_t[None, :])
        d += on[:, :, None] * self.step_v[None]
        if self._noise is not None:
            x = ts / self._dt
            k = np.clip(np.floor(x).astype(int), 0, self._noise.shape[1] - 2)
            f = (x - k)[:, None, None]
            d += (1 - f) * self._noise[:, k].transpose(1, 0, 2) + f * self._noise[
                :, k + 1
            ].transpose(1, 0, 2)
        return d
