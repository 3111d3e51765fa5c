"""The twin's speed-loop gains and rate limit by indirect inference.

The second-order model of :mod:`atcr_mj.identify.drive` describes the wheel's response, not
the MuJoCo plant behind it: a wheel on a soft, slipping contact is coupled to the body's
mass through the contact, so the harness's I-P loop with gains ``(Kp, Ki)`` does not show
``ω_n = √(Ki/J)``, ``ζ = Kp/(2√(Ki J))`` of the rigid formula (measured: a 14 Hz design,
``ω_n = 45``, ``ζ = 1``, shows ``ω_n = 56``, ``ζ = 1.24``). So the gains are found by
matching the *apparent* response (indirect inference): the twin, driven by the log's own
commands on the fitted segments without trolleys (floor ``μ`` of each; 0.8 when unknown),
is fitted with the same model, and the gains and limit are corrected until its apparent
``(ω_n, ζ, a_max)`` equal the log's (both fitted without a dead time: the twin has none,
and the rigid formula's start is near the truth only then; with a dead tick the apparent
``ω_n`` doubles). In logarithms, ``x = ln(Kp, Ki, a)`` and ``y = g(x) = ln(ζω_n, ω_n²,
a_app)`` of the twin, the target ``y*`` the log's.

**The map is noisy.** Stick-slip makes the plant's response chaotic: the twin's apparent
``y`` at ``Kp × (1 ± 1e-4)`` (a change no fit can see) differs by 0.1-2 % (measured, by seed),
and so does the truth's own log, one draw of the same noise. A Broyden-updated Jacobian
learnt from the iteration's own small steps was mostly that noise: in one seed it walked
from the start ``Kp`` 13.8 (truth 15.2) to 8.3 in four steps, 34 % off with an interval that
missed. So (:func:`match`):

1. **Jacobian** ``J = ∂y/∂x`` by central differences at the rigid formula's start ``x₀``,
   ``±`` :data:`FD_STEP` in ``ln Kp`` and ``ln Ki`` (the noise's effect on ``J`` shrinks
   with the step) and forward in ``ln a`` (whose apparent value hardly has noise).
2. **Chord steps** ``x ← x + J⁻¹ (y* − g(x))`` (at most ±0.3 per step), :data:`ITERATIONS`
   evaluations, ``J`` fixed.
3. **Parametric bootstrap of the twin's noise**: :data:`DRAWS` evaluations at the last
   ``x`` with ``Kp × (1 + δ)``, ``|δ| ≤ 2e-4``: their mean ``ȳ`` gives the last step
   ``x̂ = x + J⁻¹ (y* − ȳ)`` and their sample covariance ``S`` the noise of one evaluation.

**Interval.** ``x̂ − x_true ≈ J⁻¹ (e_log + c_log − c̄_twin)``: the log fit's measurement error
``e_log`` (covariance ``Σ_log`` from the intervals of ``ω_n``, ``ζ`` and the profile's
``a_max``), the truth's own chaotic draw ``c_log`` (covariance ``S``: the same plant) and the
mean of the twin's draws (``S/K``): ``cov x̂ = J⁻¹ (Σ_log + (1 + 1/K) S) J⁻ᵀ``. The 95 %
half-width of each ``ln x̂_i`` uses Student's t on the Satterthwaite degrees of freedom of
that sum (``S`` is estimated from ``K`` draws; ``Σ_log`` is taken as known). Only for
``drive = "harness"`` robots: a velocity-servo robot keeps its MJCF's servos.
"""

from __future__ import annotations

import math

import numpy as np

from .drive import DriveFit, fit_drive
from .estimate import Z95, Estimate, not_identifiable
from .log import Log, check_columns

ITERATIONS = 3
FD_STEP = 0.2  # in ln x
SPAN = 0.7  # the surrogate's trusted range about the start, in ln x
PROFILE_GRID = 141
BOOTSTRAP_DELTA: tuple[float, ...] = (-3e-4, -2e-4, -1e-4, 1e-4, 2e-4, 3e-4)
DRAWS = len(BOOTSTRAP_DELTA)
MU_UNKNOWN = 0.8


def _twin_log(log: Log, segments: list[int], robot_cfg, accel: float) -> Log:  # noqa: ANN001
    """The twin's noise-free response to the commands of ``segments`` as a log."""
    from ..world.trolleys import TrolleyConfig
    from .plant import drive_open_loop

    parts = []
    for s in segments:
        rows = log.rows(s)
        mu = log.mu_of(s)
        u = np.column_stack([log["cmd_v"][rows], log["cmd_w"][rows]])
        sim = drive_open_loop(robot_cfg, TrolleyConfig(), mu if math.isfinite(mu) else
                              MU_UNKNOWN, 0, u, log.dt, accel, where="identify: twin")
        n = len(rows)
        z = np.zeros(n)
        parts.append({"t": log["t"][rows], "segment": np.full(n, float(s)),
                      "floor": log["floor"][rows], "trolleys": z, "cmd_v": u[:, 0],
                      "cmd_w": u[:, 1], "wheel_l": sim["wheel_l"], "wheel_r": sim["wheel_r"],
                      "odom_x": z, "odom_y": z, "odom_th": z, "gyro_z": z,
                      "fix_x": np.full(n, np.nan), "fix_y": np.full(n, np.nan),
                      "fix_th": np.full(n, np.nan)})
    cols = {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
    return check_columns(cols, "twin")


def _features(x: np.ndarray, x0: np.ndarray, cross: bool, accel: bool) -> np.ndarray:
    """The surrogate's regressors at ``x`` (rows): quadratic in ``ln Kp, ln Ki`` about
    ``x0`` (the cross term when ``cross``), linear in ``ln a`` (when ``accel``)."""
    d = np.atleast_2d(x) - x0
    cols = [np.ones(len(d)), d[:, 0], d[:, 1], d[:, 0] ** 2, d[:, 1] ** 2]
    if cross:
        cols.append(d[:, 0] * d[:, 1])
    if accel:
        cols.append(d[:, 2])
    return np.column_stack(cols)


class Surrogate:
    """``y ≈ m(x)``, fitted by weighted least squares to the twin's evaluations."""

    def __init__(self, xs: list, ys: list, ws: list, x0: np.ndarray, accel: bool) -> None:
        x, y, w = np.array(xs), np.array(ys), np.sqrt(np.array(ws, dtype=float))
        self.x0, self.accel = x0, accel
        self.cross = len(x) >= 7 + int(accel)  # one row more than the regressors with it
        f = _features(x, x0, self.cross, accel)
        self.coef = np.linalg.lstsq(f * w[:, None], y * w[:, None], rcond=None)[0]

    def __call__(self, x: np.ndarray) -> np.ndarray:
        return _features(x, self.x0, self.cross, self.accel) @ self.coef

    def jac(self, x: np.ndarray) -> np.ndarray:
        d = x - self.x0
        rows = [np.zeros(3), np.eye(3)[0], np.eye(3)[1], 2 * d[0] * np.eye(3)[0],
                2 * d[1] * np.eye(3)[1]]
        if self.cross:
            rows.append(d[1] * np.eye(3)[0] + d[0] * np.eye(3)[1])
        if self.accel:
            rows.append(np.eye(3)[2])
        jac = self.coef.T @ np.array(rows)  # (3 outputs, 3 inputs)
        if not self.accel:
            jac[:, 2], jac[2, 2] = 0.0, 1.0
        return jac


def _solve(m: Surrogate, x_start: np.ndarray, target: np.ndarray, cov: np.ndarray,
           x0: np.ndarray, accel: bool) -> np.ndarray:
    """The ``x`` nearest ``x_start`` with ``m(x) = target`` (noise-weighted least squares,
    within :data:`SPAN` of ``x0``; ``ln a`` fixed at ``x0[2]`` unless ``accel``)."""
    from scipy.optimize import least_squares

    free = 3 if accel else 2
    w = np.linalg.cholesky(np.linalg.inv(cov[:free, :free])).T

    def full(z: np.ndarray) -> np.ndarray:
        return z if accel else np.r_[z, x0[2]]

    lo, hi = x0[:free] - SPAN, x0[:free] + SPAN
    z = least_squares(lambda z: w @ (m(full(z))[0] - target)[:free],
                      np.clip(x_start[:free], lo + 1e-9, hi - 1e-9), bounds=(lo, hi),
                      jac=lambda z: w @ m.jac(full(z))[:free, :free]).x
    return full(z)


def match(evaluate, x0: np.ndarray, target: np.ndarray, cov_log: np.ndarray,  # noqa: ANN001
          fit_accel: bool = True) -> dict | None:
    """Indirect inference of ``x = ln(Kp, Ki, a)`` (module docstring). ``evaluate(x, δ)``
    returns the twin's ``y`` at ``exp(x)`` with ``Kp × (1 + δ)``, or ``None`` when its
    response is not identified; ``fit_accel=False`` keeps ``a`` at ``x0[2]``. Returns
    ``x̂``, its 95 % interval ``lo``, ``hi`` (in ``ln x``), the noise covariance ``S`` and
    every evaluation."""
    from scipy.stats import t as student

    record: list[dict] = []
    xs: list[np.ndarray] = []
    ys: list[np.ndarray] = []
    ws: list[float] = []

    def ev(x: np.ndarray, delta: float = 0.0, kind: str = "") -> np.ndarray | None:
        y = evaluate(x, delta)
        record.append({"kind": kind, "x": [float(v) for v in np.exp(x)], "delta": delta,
                       "y": None if y is None else [float(v) for v in y]})
        return y

    def add(x: np.ndarray, y: np.ndarray, w: float = 1.0) -> None:
        xs.append(np.array(x, dtype=float))
        ys.append(np.array(y, dtype=float))
        ws.append(w)

    stencil = [np.zeros(3)]
    for i in range(2):
        for sign in (1, -1):
            e = np.zeros(3)
            e[i] = sign * FD_STEP
            stencil.append(e)
    if fit_accel:
        e = np.zeros(3)
        e[2] = FD_STEP
        stencil.append(e)
    for e in stencil:
        y = ev(x0 + e, kind="stencil")
        if y is None:
            return None
        add(x0 + e, y)
    free = 3 if fit_accel else 2
    # the metric of y: the log's error (the twin's noise enters once the draws measure it)
    x = x0.copy()
    for _ in range(ITERATIONS):
        x = _solve(Surrogate(xs, ys, ws, x0, fit_accel), x, target, cov_log, x0, fit_accel)
        y = ev(x, kind="step")
        if y is None:
            return None
        add(x, y)
    draws = [ev(x, d, kind="bootstrap") for d in BOOTSTRAP_DELTA]
    if any(d is None for d in draws):
        return None
    dr = np.array(draws)
    k = len(dr)
    s_cov = np.cov(dr.T, ddof=1)
    add(x, dr.mean(axis=0), float(k))
    cov = cov_log + (1 + 1 / k) * s_cov
    m = Surrogate(xs, ys, ws, x0, fit_accel)
    x_hat = _solve(m, x, target, cov, x0, fit_accel)
    # the quantile: Student's t on the Satterthwaite degrees of freedom at x_hat
    try:
        inv = np.linalg.inv(m.jac(x_hat))
    except np.linalg.LinAlgError:
        return None
    noise = np.diag(inv @ ((1 + 1 / k) * s_cov) @ inv.T)
    var = np.diag(inv @ cov_log @ inv.T) + noise
    nu = np.where(noise > 0, var**2 / np.maximum(noise, 1e-300) ** 2 * (k - 1), 1e6)
    q = student.ppf(0.975, np.clip(nu, 1.0, 1e6))
    lo, hi = _profile_interval(m, x_hat, target, np.linalg.inv(cov[:free, :free]), x0,
                               fit_accel, q)
    return {"x": x_hat, "lo": lo, "hi": hi, "noise_cov": s_cov, "record": record,
            "half_linear": q * np.sqrt(var)}


def _profile_interval(m: Surrogate, x_hat: np.ndarray, target: np.ndarray,
                      prec: np.ndarray, x0: np.ndarray, accel: bool, q: np.ndarray
                      ) -> tuple[np.ndarray, np.ndarray]:
    """Each coordinate's range over ``{x : Q(x) ≤ q_i²}``, ``Q = (m(x) − y*)ᵀ Σ⁻¹ (m(x) −
    y*)`` (profile: the other coordinates free), on a grid within :data:`SPAN` of ``x0``;
    the surrogate is linear in ``ln a``, so ``Q`` is minimised over it in closed form."""
    g = np.linspace(-SPAN, SPAN, PROFILE_GRID)
    u1, u2 = np.meshgrid(x0[0] + g, x0[1] + g, indexing="ij")
    pts = np.column_stack([u1.ravel(), u2.ravel(), np.full(u1.size, x_hat[2])])
    base = (m(pts) - target)[:, :len(prec)]  # at a = a_hat
    if accel:
        col = m.coef[-1]  # dy/d ln a
        den = float(col @ prec @ col)
        da = -(base @ prec @ col) / den  # the best ln a - a_hat at each (Kp, Ki)
        r = base + da[:, None] * col[None, :]
    else:
        da, r = np.zeros(len(pts)), base
    qmin = np.einsum("ij,jk,ik->i", r, prec, r).reshape(u1.shape)
    lo, hi = x_hat.copy(), x_hat.copy()
    for i in range(2):
        prof = qmin.min(axis=1 - i)
        axis = x0[i] + g
        inside = axis[prof <= q[i] ** 2]
        if len(inside):
            lo[i], hi[i] = min(inside.min(), x_hat[i]), max(inside.max(), x_hat[i])
        step = g[1] - g[0]
        lo[i], hi[i] = lo[i] - step / 2, hi[i] + step / 2  # the grid's resolution
    if accel:  # a's range: for each (Kp, Ki), Q(a) = qmin + den (a - a*)^2 <= q^2
        room = np.maximum(q[2] ** 2 - qmin.ravel(), 0.0)
        ok = room > 0
        if ok.any():
            half = np.sqrt(room[ok] / den)
            lo[2] = min(x_hat[2], float((x_hat[2] + da[ok] - half).min()))
            hi[2] = max(x_hat[2], float((x_hat[2] + da[ok] + half).max()))
    return lo, hi


def twin_gains(log: Log, segments: list[int], apparent: DriveFit, robot: str, r: float,
               b: float, speed_max: float, per_side: int
               ) -> tuple[Estimate, Estimate, Estimate, list[dict]]:
    """``(speed_kp, speed_ki, wheel_accel_max)`` of the twin and its evaluations' record."""
    from ..world.robot import RobotConfig, effective_wheel_inertia, wheel_armature
    from ..world.robot_spec import read_robot_spec

    accel = apparent.accel_max
    names = (("speed_kp", "N*m*s/rad"), ("speed_ki", "N*m/rad"))
    if read_robot_spec(robot).drive != "harness":
        why = ("the robot spec's drive is \"velocity\": its MJCF's servos are the drive, the "
               "harness's speed-loop gains do not apply")
        fix = 'use a drive = "harness" spec to fit gains'
        return (not_identifiable(*names[0], why, fix), not_identifiable(*names[1], why, fix),
                accel, [])
    alone = [s for s in segments if log.group(s)[1] == 0] or segments
    if apparent.dead_ticks:  # the match is made without a dead time (the twin has none)
        apparent = fit_drive(log, segments, r, b, speed_max, per_side, 0)
    wn, zeta, accel = apparent.omega_n, apparent.zeta, apparent.accel_max
    if not (wn.identified and zeta.identified):
        return (not_identifiable(*names[0], wn.reason, wn.remedy),
                not_identifiable(*names[1], wn.reason, wn.remedy), accel, [])
    base = RobotConfig(spec=robot)
    j = effective_wheel_inertia(wheel_armature(base), base.mass)
    w_t, z_t = float(wn.value), float(zeta.value)  # type: ignore[arg-type]
    a_t = float(accel.value) if accel.identified else 1e9  # type: ignore[arg-type]
    x0 = np.log([2 * z_t * w_t * j, w_t**2 * j, a_t])  # kp, ki, a
    target = np.log([z_t * w_t, w_t**2, a_t])
    # the log fit's measurement covariance of y = (ln z + ln w, 2 ln w, ln a)
    sw = (math.log(float(wn.hi)) - math.log(float(wn.lo))) / (2 * Z95)  # type: ignore[arg-type]
    sz = (float(zeta.hi) - float(zeta.lo)) / (2 * Z95 * z_t)  # type: ignore[arg-type]
    sa = ((math.log(float(accel.hi)) - math.log(float(accel.lo))) / (2 * Z95)  # type: ignore[arg-type]
          if accel.identified else 0.0)
    cov_log = np.array([[sz**2 + sw**2, 2 * sw**2, 0.0], [2 * sw**2, 4 * sw**2, 0.0],
                        [0.0, 0.0, sa**2]])

    def evaluate(x: np.ndarray, delta: float) -> np.ndarray | None:
        kp, ki, a = (float(v) for v in np.exp(x))
        cfg = RobotConfig(spec=robot, speed_kp=kp * (1 + delta), speed_ki=ki)
        fit = fit_drive(_twin_log(log, alone, cfg, a), alone, r, b, speed_max, per_side, 0)
        if not (fit.omega_n.identified and fit.zeta.identified):
            return None
        w_i, z_i = float(fit.omega_n.value), float(fit.zeta.value)  # type: ignore[arg-type]
        a_i = float(fit.accel_max.value) if fit.accel_max.identified else a  # type: ignore[arg-type]
        return np.log([z_i * w_i, w_i**2, a_i])

    got = match(evaluate, x0, target, cov_log, fit_accel=accel.identified)
    if got is None:
        why = "the twin's own response was not identified while matching the log's"
        fix = "drive speed steps (cmd_v 0 -> 0.5 -> 0.2 m/s, each held >= 1 s)"
        return (not_identifiable(*names[0], why, fix), not_identifiable(*names[1], why, fix),
                accel, [])
    x, lo, hi = np.exp(got["x"]), np.exp(got["lo"]), np.exp(got["hi"])
    how = (f"indirect inference: the twin's apparent response matched (central-difference "
           f"Jacobian, {ITERATIONS} chord steps, {DRAWS} draws of the twin's noise; interval "
           "with the log's error and the truth's and twin's noise)")
    kp_e, ki_e = (Estimate(n, u, float(x[i]), float(lo[i]), float(hi[i]), how, n=wn.n)
                  for i, (n, u) in enumerate(names))
    if accel.identified:
        accel = Estimate("wheel_accel_max", accel.unit, float(x[2]), float(lo[2]),
                         float(hi[2]), accel.method + "; " + how, n=accel.n)
    return kp_e, ki_e, accel, got["record"]
