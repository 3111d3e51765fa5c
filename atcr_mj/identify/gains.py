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

**The map is noisy and not linear.** Stick-slip makes the plant's response chaotic: the
twin's apparent ``y`` at ``Kp × (1 ± 1e-4)`` (a change no fit can see) differs by 0.02-2 %
(measured, by seed), and the truth's own log is one draw of the same noise. And ``ζω_n``
need not be monotonic in ``Kp`` (development truth 101: 66.2 / 67.7 / 64.8 at ``Kp`` × 0.82
/ 1 / 1.22), so two gains can show the same response. A Broyden-updated Jacobian learnt
from the iteration's own small, noisy steps walked that seed from the start's ``Kp`` 13.8
(truth 15.2) to 8.3, 34 % off with an interval that missed. So (:func:`match`):

1. **Global surrogate.** The twin at the rigid formula's start ``x₀`` and at ``±``
   :data:`FD_STEP` in ``ln Kp``, ``ln Ki`` (``+`` in ``ln a``); a quadratic in ``ln Kp,
   ln Ki`` and linear in ``ln a`` (:class:`Surrogate`, the cross term once there are points
   for it) is fitted to every evaluation, solved for ``y*`` (noise-weighted least squares,
   :func:`_solve`) and the twin evaluated there, :data:`ITERATIONS` times.
2. **The twin's noise**: :data:`DRAWS` evaluations at the last ``x`` with ``Kp × (1 + δ)``,
   ``|δ| ≤ 3e-4``: their mean ``ȳ`` and sample covariance ``S``.
3. **Local surrogate**: ``ȳ`` and a stencil of :data:`LOCAL_STEP` about ``x``; solved for
   ``y*``, it gives ``x̂``.

**Interval** (every error source the method has): ``x̂ − x_true`` comes from the log fit's
measurement error (covariance ``Σ_log`` from the intervals of ``ω_n``, ``ζ`` and the
profile's ``a_max``), the truth's own noise draw (``S``: the same plant), the twin's noise
in every evaluation the surrogate is fitted to (``S``, ``S/K`` for the mean), the
uncertainty of ``S`` itself (``K`` draws) and the other branch. (a) A parametric bootstrap
through the local surrogate (:func:`_bootstrap`, :data:`BOOT` replicates): each redraws
the twin's noise in the local evaluations and the log's target, with ``S`` scaled by
``(K−1)/χ²_{K−1}``, refits and solves again; the 2.5-97.5 % range of its ``x̂``. (b) The
profile of the global surrogate, ``Q(x) − Q_min ≤ q²`` with ``Q = (m(x) − y*)ᵀ (Σ_log +
(1 + 1/K) S)⁻¹ (m(x) − y*)`` and ``q`` the bootstrap's half-width over the linearised
standard deviation (at least 1.96): a second branch within the noise widens the interval.
The interval is the hull of (a) and (b). Only for ``drive = "harness"`` robots: a
velocity-servo robot keeps its MJCF's servos.
"""

from __future__ import annotations

import math

import numpy as np

from .drive import DriveFit, fit_drive
from .estimate import Z95, Estimate, not_identifiable
from .log import Log, check_columns

ITERATIONS = 2
FD_STEP = 0.2  # in ln x: the start's stencil
LOCAL_STEP = 0.07  # in ln x: the stencil about the match
SPAN = 0.7  # the solutions' range about a surrogate's centre, in ln x
BOOT = 300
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

    for e in _stencil(FD_STEP, fit_accel):
        y = ev(x0 + e, kind="stencil")
        if y is None:
            return None
        add(x0 + e, y)
    x = x0.copy()
    for _ in range(ITERATIONS):  # the metric of y: the log's error
        x = _solve(Surrogate(xs, ys, ws, x0, fit_accel), x, target, cov_log, x0, fit_accel)
        y = ev(x, kind="step")
        if y is None:
            return None
        add(x, y)
    draws = [ev(x, d, kind="noise") for d in BOOTSTRAP_DELTA]
    if any(d is None for d in draws):
        return None
    dr = np.array(draws)
    k = len(dr)
    s_cov = np.cov(dr.T, ddof=1)
    # the local surrogate: the draws' mean at x and a small stencil about it
    lx, ly, lw = [x.copy()], [dr.mean(axis=0)], [float(k)]
    for e in _stencil(LOCAL_STEP, fit_accel):
        if not e.any():
            continue
        y = ev(x + e, kind="local")
        if y is None:
            return None
        lx.append(x + e)
        ly.append(y)
        lw.append(1.0)
    local = Surrogate(lx, ly, lw, x, fit_accel)
    cov = cov_log + (1 + 1 / k) * s_cov
    x_hat = _solve(local, x, target, cov, x, fit_accel)
    boot = _bootstrap(local, lx, lw, x, x_hat, cov_log, s_cov, k, fit_accel)
    lo = np.minimum(np.percentile(boot, 2.5, axis=0), x_hat)
    hi = np.maximum(np.percentile(boot, 97.5, axis=0), x_hat)
    # the global surrogate of every evaluation: other x with the same response (a second
    # branch) join the interval through its profile, at the local bootstrap's quantile
    for xi, yi, wi in zip(lx[1:], ly[1:], lw[1:], strict=True):
        add(xi, yi, wi)
    add(x, dr.mean(axis=0), float(k))
    free = 3 if fit_accel else 2
    glob = Surrogate(xs, ys, ws, x0, fit_accel)
    sd_lin = _linear_sd(local, x_hat, cov)
    q = np.where(sd_lin > 0, (hi - lo) / 2 / np.maximum(sd_lin, 1e-300), Z95)
    glo, ghi = _profile_interval(glob, x_hat, target, np.linalg.inv(cov[:free, :free]), x0,
                                 fit_accel, np.maximum(q, Z95))
    return {"x": x_hat, "lo": np.minimum(lo, glo), "hi": np.maximum(hi, ghi),
            "local": (lo, hi), "global": (glo, ghi), "noise_cov": s_cov, "record": record}


def _linear_sd(m: Surrogate, x: np.ndarray, cov: np.ndarray) -> np.ndarray:
    """The linearised standard deviation of ``x̂`` at ``x``: ``√diag(J⁻¹ Σ J⁻ᵀ)``."""
    try:
        inv = np.linalg.inv(m.jac(x))
    except np.linalg.LinAlgError:
        return np.zeros(3)
    return np.sqrt(np.maximum(np.diag(inv @ cov @ inv.T), 0.0))


def _stencil(step: float, accel: bool) -> list[np.ndarray]:
    """The centre, ``±step`` in ``ln Kp`` and ``ln Ki``, ``+step`` in ``ln a`` (if fitted)."""
    out = [np.zeros(3)]
    for i in range(2):
        for sign in (1, -1):
            e = np.zeros(3)
            e[i] = sign * step
            out.append(e)
    if accel:
        e = np.zeros(3)
        e[2] = step
        out.append(e)
    return out


def _bootstrap(local: Surrogate, lx: list, lw: list, centre: np.ndarray, x_hat: np.ndarray,
               cov_log: np.ndarray, s_cov: np.ndarray, k: int, accel: bool) -> np.ndarray:
    """:data:`BOOT` parametric bootstrap replicates of ``x̂`` through the local surrogate
    (module docstring): each redraws the twin's noise in its evaluations and the log's
    target, with the noise covariance ``c S`` scaled by ``c = (K−1)/χ²_{K−1}`` (``S`` is
    itself estimated from ``K`` draws), refits the surrogate and solves it again."""
    from scipy.stats import chi2

    rng = np.random.default_rng(0)
    fitted = local(np.array(lx))
    y_hat = local(x_hat)[0]
    out = []
    for _ in range(BOOT):
        c = (k - 1) / chi2.rvs(k - 1, random_state=rng)
        noise = rng.multivariate_normal(np.zeros(3), c * s_cov, size=len(lx), method="eigh")
        ys = fitted + noise / np.sqrt(np.array(lw))[:, None]
        target = y_hat + rng.multivariate_normal(np.zeros(3), cov_log + c * s_cov,
                                                 method="eigh")
        m = Surrogate(lx, list(ys), lw, centre, accel)
        out.append(_solve(m, x_hat, target, cov_log + (1 + 1 / k) * c * s_cov, centre, accel))
    return np.array(out)


def _profile_interval(m: Surrogate, x_hat: np.ndarray, target: np.ndarray,
                      prec: np.ndarray, x0: np.ndarray, accel: bool, q: np.ndarray
                      ) -> tuple[np.ndarray, np.ndarray]:
    """Each coordinate's range over ``{x : Q(x) − Q_min ≤ q_i²}``, ``Q = (m(x) − y*)ᵀ Σ⁻¹
    (m(x) − y*)`` (profile: the other coordinates free; ``Q_min > 0`` when the surrogate
    cannot reach ``y*``), on a grid within :data:`SPAN` of ``x0``;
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
    qmin -= min(float(qmin.min()), _q(m, x_hat, target, prec))  # relative to the best fit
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


def _q(m: Surrogate, x: np.ndarray, target: np.ndarray, prec: np.ndarray) -> float:
    r = (m(x)[0] - target)[:len(prec)]
    return float(r @ prec @ r)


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
    how = (f"indirect inference: the twin's apparent response matched through surrogates "
           f"of it ({DRAWS} draws of the twin's noise; interval: parametric bootstrap with "
           "the log's error and the truth's and twin's noise, and the global profile)")
    kp_e, ki_e = (Estimate(n, u, float(x[i]), float(lo[i]), float(hi[i]), how, n=wn.n)
                  for i, (n, u) in enumerate(names))
    if accel.identified:
        accel = Estimate("wheel_accel_max", accel.unit, float(x[2]), float(lo[2]),
                         float(hi[2]), accel.method + "; " + how, n=accel.n)
    return kp_e, ki_e, accel, got["record"]
