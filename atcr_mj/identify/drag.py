"""Trolley drag ``Crr·m`` (kg per trolley) from the hitch force or the wheel torques.

The harness's trolleys roll with Coulomb rolling resistance (:mod:`atcr_mj.world.trolleys`):
a chain of ``n`` trolleys of mass ``m`` drags ``F ≈ n Crr m g`` at a steady speed. Steady
straight towing: the command has been constant for :data:`HOLD` s with ``cmd_w = 0`` and
``|cmd_v| ≥ 0.1 m/s``.

**Two numbers.** :func:`fit_drag` measures the *physical* drag per trolley over ``g``,
``F/(n g)`` on those rows (reported as ``trolley_drag_per_g``). The harness's own chain does
not drag exactly ``n Crr m g`` there: measured over a log's steady rows, 3 trolleys drag
1.0018-1.018 × ``3 Crr m g`` (Crr 0.04-0.01; +0.26 % even long after a speed change, and more
while a low-Crr chain still settles after one, 1.5 s is not enough for it), so ``F/(n g)`` is
0.2-1.9 % above the ``Crr·m`` that made the log. What the twin needs is the parameter that
makes *its* chain drag what the log's did, so :func:`calibrate_drag` estimates that
(``trolley_crr_m``, the model's ``Crr·m``, what ``set.txt`` sets): the twin's chain is driven
by the log's own commands on the same segments at ``c₀ = F/(n g)`` (the same floor ``μ``,
trolley count and drive), the same estimator is applied to its noise-free hitch force or
torques, and its excess ``b = ĉ_twin(c₀) − c₀`` is subtracted: ``Crr·m = c₀ − b`` (``b``
changes by ~0.004 kg per kg of ``Crr·m``, so evaluating it at ``c₀`` rather than at the
answer costs < 1e-4 kg). The interval of ``Crr·m`` adds the twin's own standard error of
``b`` (the chain's transients on those rows, Newey-West) in quadrature to the log's.

* **Hitch force** (column ``hitch``): ``Crr·m = F/(n g)`` per steady sample; the estimate is
  their mean (interval of a mean of correlated samples, :mod:`atcr_mj.identify.estimate`).
* **Wheel torques** (``torque_l``, ``torque_r``, no hitch column): the drive force
  ``F_d = (τ_l + τ_r)/r`` at steady speed is the robot's own resistance plus the chain's, so
  ``Crr·m = (F̄_d(n) − F̄_d(0))/(n g)`` against the segments of the same floor without
  trolleys (the difference of two means; their standard errors add in quadrature).
"""

from __future__ import annotations

import numpy as np

from .chi import steady
from .estimate import Z95, Estimate, ar1_inflation, not_identifiable
from .log import Log

G = 9.81
HOLD = 1.5  # s
MIN_SAMPLES = 100
NAME, UNIT = "trolley_crr_m", "kg"


def _steady_straight(log: Log, segments: list[int]) -> np.ndarray:
    """Rows (indices into ``log``) of steady straight driving in ``segments``."""
    out = []
    for s in segments:
        rows = log.rows(s)
        v, w = log["cmd_v"][rows], log["cmd_w"][rows]
        ok = steady(v, w, log.dt, HOLD) & (w == 0) & (np.abs(v) >= 0.1)
        out.append(rows[ok])
    return np.concatenate(out) if out else np.zeros(0, dtype=int)


def _mean_se(x: np.ndarray) -> tuple[float, float]:
    return float(x.mean()), float(x.std(ddof=1)) * float(np.sqrt(ar1_inflation(x) / len(x)))


def fit_drag(log: Log, segments: list[int], r: float) -> Estimate:
    """The physical drag per trolley over ``g``, ``F/(n g)`` (kg), over all towing segments
    of ``segments``, named ``trolley_crr_m`` (:func:`calibrate_drag` turns it into the
    model's ``Crr·m``; :func:`physical` renames it ``trolley_drag_per_g``)."""
    towing = [s for s in segments if log.group(s)[1] > 0]
    if not towing:
        return not_identifiable(NAME, UNIT, "no segment tows trolleys",
                                "tow >= 1 trolley straight at a steady speed for >= 10 s")
    rows = _steady_straight(log, towing)
    if len(rows) < MIN_SAMPLES:
        return not_identifiable(
            NAME, UNIT, f"{len(rows)} samples of steady straight towing ({MIN_SAMPLES} "
            f"needed: cmd_w = 0, |cmd_v| >= 0.1 m/s held >= {HOLD:g} s)",
            "tow straight at a constant speed for >= 3 s at a time")
    n = log["trolleys"][rows]
    if log.has("hitch"):
        x = log["hitch"][rows] / (n * G)
        m, se = _mean_se(x)
        return Estimate(NAME, UNIT, m, m - Z95 * se, m + Z95 * se,
                        "hitch force / (n g) on steady straight tows", residuals=x - m,
                        n=len(x))
    if not log.has("torque_l"):
        return not_identifiable(NAME, UNIT, "the log has neither a hitch column nor wheel "
                                "torques", "log the hitch force, or torque_l and torque_r")
    alone = [s for s in segments if log.group(s)[1] == 0]
    base = _steady_straight(log, alone)
    if len(base) < MIN_SAMPLES:
        return not_identifiable(
            NAME, UNIT, "from torques the chain's drag is the difference to driving alone, "
            f"and the log has {len(base)} steady straight samples without trolleys",
            "drive straight at a steady speed without trolleys too (>= 3 s at a time)")
    drive = (log["torque_l"] + log["torque_r"]) / r * np.sign(log["cmd_v"])
    f0, se0 = _mean_se(drive[base])
    x = (drive[rows] - f0) / (n * G)
    m, se1 = _mean_se(x)
    se = float(np.hypot(se1, se0 / (float(n.mean()) * G)))
    return Estimate(NAME, UNIT, m, m - Z95 * se, m + Z95 * se,
                    "(drive force towing - alone) / (n g), steady straight", residuals=x - m,
                    n=len(x))


PHYSICAL = "trolley_drag_per_g"


def physical(raw: Estimate) -> Estimate:
    """``raw`` of :func:`fit_drag` as the physical drag ``F/(n g)`` (module docstring)."""
    import dataclasses

    return dataclasses.replace(raw, name=PHYSICAL, method=raw.method + "; the physical drag "
                               "per trolley over g, not the model's Crr*m")


def _twin_drag_log(log: Log, segments: list[int], robot_cfg, trolley_cfg,  # noqa: ANN001
                   accel: float) -> Log:
    """The twin's noise-free hitch force and torques on ``segments`` (their trolley counts
    and floors; μ 0.8 when unknown) as a log with the same rows."""
    import math

    from .log import check_columns
    from .plant import drive_open_loop

    parts = []
    for s in segments:
        rows = log.rows(s)
        mu = log.mu_of(s)
        u = np.column_stack([log["cmd_v"][rows], log["cmd_w"][rows]])
        sim = drive_open_loop(robot_cfg, trolley_cfg, mu if math.isfinite(mu) else 0.8,
                              log.group(s)[1], u, log.dt, accel, where="identify: drag twin")
        n = len(rows)
        z = np.zeros(n)
        parts.append({"t": log["t"][rows], "segment": log["segment"][rows],
                      "floor": log["floor"][rows], "trolleys": log["trolleys"][rows],
                      "cmd_v": u[:, 0], "cmd_w": u[:, 1], "wheel_l": sim["wheel_l"],
                      "wheel_r": sim["wheel_r"], "odom_x": z, "odom_y": z, "odom_th": z,
                      "gyro_z": z, "fix_x": np.full(n, np.nan), "fix_y": np.full(n, np.nan),
                      "fix_th": np.full(n, np.nan), "torque_l": sim["torque_l"],
                      "torque_r": sim["torque_r"], "hitch": sim["hitch"]})
    cols = {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
    if not log.has("hitch"):
        del cols["hitch"]
    return check_columns(cols, "drag twin")


def calibrate_drag(raw: Estimate, log: Log, segments: list[int], r: float, robot_cfg,  # noqa: ANN001
                   accel: float) -> Estimate:
    """The model's ``Crr·m`` from the physical ``raw = F/(n g)`` of :func:`fit_drag`, through
    the twin's own chain (module docstring); ``raw`` unchanged when not identified."""
    from ..world.trolleys import TrolleyConfig

    if not raw.identified:
        return raw
    c0 = max(float(raw.value), 1e-6)  # type: ignore[arg-type]
    mass = TrolleyConfig().mass
    used = [s for s in segments if log.group(s)[1] > 0]
    if not log.has("hitch"):  # the torque route also needs the same floors driven alone
        floors = {log.group(s)[0] for s in used}
        used += [s for s in segments if log.group(s)[1] == 0 and log.group(s)[0] in floors]
    twin = fit_drag(_twin_drag_log(log, used, robot_cfg,
                                   TrolleyConfig(mass=mass, rolling_resistance=c0 / mass),
                                   accel), used, r)
    if not twin.identified:
        return raw
    excess = float(twin.value) - c0  # type: ignore[arg-type]
    half_log = (float(raw.hi) - float(raw.lo)) / 2  # type: ignore[arg-type]
    half_twin = (float(twin.hi) - float(twin.lo)) / 2  # type: ignore[arg-type]
    half = float(np.hypot(half_log, half_twin))
    value = float(raw.value) - excess  # type: ignore[arg-type]
    return Estimate(NAME, UNIT, value, value - half, value + half,
                    raw.method + f"; calibrated through the twin's chain (it drags "
                    f"{1 + excess / c0:.4f} x n Crr m g on these rows): the model's Crr*m",
                    residuals=raw.residuals, n=raw.n)
