"""Wheel-velocity mapper: the kinematic command ``(v, ω)`` → skid-steer wheel speeds.

Skid-steer ICR model (Pentzer, Brennan & Reichard, JFR 2014) in its symmetric form: with
track speeds ``V_l = r ω_l`` and ``V_r = r ω_r`` and the instantaneous centres of rotation
of the two sides at ``y_ICRl = −y_ICRr = χ b / 2``::

    v = (V_r + V_l) / 2,        ω = (V_r − V_l) / (χ b),

so the inverse map is ``V_{l,r} = v ∓ ω χ b / 2``; all wheels of a side (front and rear;
a differential drive has one) share a speed. ``b`` is the geometric track and ``χ ≥ 1`` the
*effective-track factor*: ``χ = 1`` is the ideal differential drive, real skid-steer robots
need more (Clearpath Husky uses 1.875).
``χ`` depends on the floor friction; :mod:`atcr_mj.calibrate` measures ``χ(μ)`` and ships a
quadratic fit (``models/calibration.json``, read by ``atcr_mj.world.assets.load_calibration``:
this module reads no files); whoever builds the mapper passes it to :func:`chi_of_mu`.

Limits that preserve the commanded curvature ``κ = ω / v``: the whole wheel-speed vector
is scaled by one factor ``s ∈ [0, 1]``, the largest that keeps every wheel within
``±wheel_speed_max`` and within ``±wheel_accel_max · h`` of its previous command. If no such
``s`` exists (e.g. reversing a turn faster than the acceleration allows) each wheel is rate-
limited on its own and the step is flagged ``curvature_kept = False``. The *applied* input
``u_applied`` is the ``(v, ω)`` that the limited wheel speeds mean under the same model; the
observers are given it, which keeps the disturbance estimate from winding up on saturation.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..checks import friction, nonneg, positive

Array = np.ndarray


@dataclass
class MapperConfig:
    track_factor: float = field(
        default=0.0,
        metadata={"help": "effective-track factor chi; 0 = from the calibration at mapper.mu "
                  "and the towed trolley count, 1 = ideal"},
    )
    mu: float = field(
        default=0.6,
        metadata={"help": "floor friction the mapper assumes for chi(mu); never the true floor "
                  "mu (assumption: the operator's nominal value for a dry terminal floor; "
                  "rubber on dry sealed concrete 0.6-0.85, Engineering ToolBox friction table)"},
    )
    wheel_accel_max: float = field(
        default=40.0, metadata={"help": "wheel acceleration limit of the command (rad/s^2); "
                                "a controller setting, not a physical parameter (the physics "
                                "scenarios use 100: 8 m/s^2 at the rim, above the tyres' "
                                "mu*g, so it does not limit traction)"}
    )
    wheel_speed_max: float = field(
        default=0.0, metadata={"help": "wheel speed limit (rad/s); 0 = the robot's limit"}
    )

    def __post_init__(self) -> None:
        self.check()

    def check(self, prefix: str = "mapper.") -> None:
        nonneg(prefix + "track_factor", self.track_factor, " (0 = from the calibration)")
        positive(prefix + "wheel_accel_max", self.wheel_accel_max, " rad/s^2")
        nonneg(prefix + "wheel_speed_max", self.wheel_speed_max, " rad/s (0 = the robot's limit)")
        friction(prefix + "mu", self.mu)


def chi_of_mu(mu: Array | float, calibration: dict | None, trolleys: int = 0) -> Array:
    """``χ(μ)`` from the calibration's polynomial (clipped to its μ range), 1 without one.

    With a chain of ``trolleys`` and per-chain fits in the calibration (``by_trolleys``),
    ``χ`` is interpolated linearly in the trolley count between the calibrated counts (and
    held beyond them); otherwise the robot-alone fit is used.
    """
    mu = np.asarray(mu, dtype=float)
    if calibration is None:
        return np.ones_like(mu)

    def fit(c: dict) -> Array:
        lo, hi = c["mu_range"]
        return np.maximum(np.polyval(c["chi_poly"], np.clip(mu, lo, hi)), 1.0)

    by = calibration.get("by_trolleys")
    if not by:
        return fit(calibration)
    counts = sorted(int(k) for k in by)
    chis = np.array([fit(by[str(k)]) for k in counts])
    return np.asarray(np.interp(trolleys, counts, chis)) if mu.ndim == 0 else np.array(
        [np.interp(trolleys, counts, chis[:, j]) for j in range(mu.size)]).reshape(mu.shape)


ATCR_SIDES: tuple[int, ...] = (0, 1, 0, 1)
"""Side of each wheel (0 = left, 1 = right) of the ATCR, whose wheels are fl, fr, rl, rr."""


class WheelMapper:
    """Batched ``(v, ω)`` → one speed per wheel with curvature-keeping limits.

    ``sides`` gives each wheel's side (0 = left, 1 = right) in the wheel order of the robot
    (its actuators' order in the model; the ATCR's fl, fr, rl, rr by default): every wheel of
    a side gets that side's speed.
    """

    def __init__(self, radius: float, track: float, chi: Array | float, speed_max: float,
                 accel_max: float, h: float, sides: tuple[int, ...] = ATCR_SIDES) -> None:
        self.r, self.b = float(radius), float(track)
        self.chi = np.asarray(chi, dtype=float)
        self.speed_max, self.accel_max, self.h = float(speed_max), float(accel_max), float(h)
        self.wheel_side = np.asarray(sides, dtype=int)
        if self.wheel_side.ndim != 1 or set(self.wheel_side.tolist()) != {0, 1}:
            raise ValueError(f"sides must give every wheel a side 0 (left) or 1 (right) and "
                             f"each side a wheel, got {sides}")

    def reset(self, n: int) -> None:
        self.prev = np.zeros((n, 2))  # previous [left, right] wheel-speed command

    def sides(self, u: Array) -> Array:
        """Unlimited ``[ω_l, ω_r]`` wheel speeds (rad/s) for ``u = [v, ω]``."""
        half = 0.5 * self.chi * self.b * u[:, 1]
        out = np.empty((len(u), 2))  # columns written in place (np.stack is slow per tick)
        out[:, 0], out[:, 1] = u[:, 0] - half, u[:, 0] + half
        out /= self.r
        return out

    def unicycle(self, sides: Array) -> Array:
        """``(v, ω)`` that wheel speeds ``[ω_l, ω_r]`` mean under the same ICR model."""
        V = sides * self.r
        out = np.empty((len(V), 2))
        out[:, 0], out[:, 1] = 0.5 * (V[:, 0] + V[:, 1]), (V[:, 1] - V[:, 0]) / (self.chi * self.b)
        return out

    def __call__(self, u: Array) -> tuple[Array, Array, Array, Array]:
        """Return ``wheel_cmd (N, W)``, ``u_applied (N, 2)``, ``limited (N,)``, ``kept (N,)``
        (``W`` wheels, in the order of ``sides``)."""
        w = self.sides(u)
        dv = self.accel_max * self.h
        # feasible scale interval per side: |s w| <= W and |s w - p| <= dv (both sides at once)
        p = self.prev
        p_lo, p_hi = p - dv, p + dv
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            nz = np.abs(w) > 1e-12
            a, c = p_lo / w, p_hi / w
            lo_j = np.where(nz, np.minimum(a, c), np.where(np.abs(p) > dv, np.inf, -np.inf))
            hi_j = np.where(nz, np.minimum(np.maximum(a, c), self.speed_max / np.abs(w)),
                            np.inf)  # a zero command is feasible iff |p| <= dv
        lo = np.maximum(lo_j.max(axis=1), 0.0)
        hi = np.minimum(hi_j.min(axis=1), 1.0)
        kept = lo <= hi
        s = np.where(kept, np.clip(hi, 0.0, 1.0), 1.0)
        out = s[:, None] * w
        if not kept.all():  # fallback: per-wheel rate limit and speed clip (curvature lost)
            fb = np.clip(np.clip(w, p_lo, p_hi), -self.speed_max, self.speed_max)
            out = np.where(kept[:, None], out, fb)
        self.prev = out
        limited = (s < 1.0 - 1e-12) | ~kept
        wheel = out[:, self.wheel_side]  # the ATCR: [fl, fr, rl, rr] = [l, r, l, r]
        return wheel, self.unicycle(out), limited, kept
