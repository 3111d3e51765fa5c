"""The sensing parameters: the localisation's σ and latency (against odometry) and the gyro's
noise density and bias (standing still).

**Gyro.** Standing still (command zero for :data:`STILL_HOLD` s and every wheel slower than
0.02 rad/s) the gyro reads ``g_k = ω_k + b + σ_g/√h · n_k`` (the sensing model of
:mod:`atcr_mj.sensing.sensors`), ``ω_k`` what the body still does: it rocks on its tyres
(measured in the harness: a 0.4-0.5 mrad/s std at standstill, 16-23 % of the variance of a
quiet gyro's 1.1 mrad/s per sample, so ``std(g)`` read its density 8-10 % high). So
``b̂ = mean(g)`` (interval of a mean; the rocking averages out) and the density is taken
from the differences of consecutive still samples, where the slow rocking cancels (< 0.01 %
of their variance, measured) and the white noise doubles: ``σ̂_g² = h · mean(Δg²)/2`` over
the ``N`` differences. Its interval is χ² on ``ν = 2N/3`` degrees of freedom (consecutive
differences share a sample: ``var(σ̂_g²) = 3σ_g⁴/N`` instead of ``2σ_g⁴/N``):
``σ̂_g √(ν/χ²_{0.975,0.025; ν})``.

**Localisation.** A pose ``z_j`` logged at ``t_j`` describes the robot at ``t_j − τ``. Over a
short interval dead reckoning is accurate, so non-overlapping pairs of consecutive fixes
``(j, j+1)`` are compared with it between ``t_j − τ`` and ``t_{j+1} − τ``:

    r_θ,j(τ) = wrap(z_θ,j+1 − z_θ,j − (θ_g(t_{j+1} − τ) − θ_g(t_j − τ))),
    r_xy,j(τ) = R(−z_θ,j) (z_{j+1} − z_j)_xy − R(−θ_o(t_j − τ)) (p_o(t_{j+1} − τ) − p_o(t_j − τ)),

with ``θ_g`` the integrated gyro and ``p_o, θ_o`` the odometry (both moves in their own body
frame, so a slow odometry drift cancels). ``τ̂`` minimises ``Σ r_θ,j(τ)²`` on a grid of
``h/4`` (interpolated linearly), refined by a parabola: the heading channel, because wheel
odometry over-reads while the wheels slip in an acceleration, which correlates with the very
speed changes that reveal a delay and biased ``τ̂`` by +30 ms in a test (the gyro does not
slip). Its interval is the 2.5–97.5 % range of the minimiser over :data:`BOOTSTRAP`
resamplings of the pairs (the cost matrix is computed once). Each coordinate of
``z_{j+1} − z_j`` carries ``2σ²``, so ``σ̂_xy² = mean(r_x² + r_y²)/4`` (χ² interval on ``2 n``
degrees of freedom) and ``σ̂_θ² = mean(r_θ²)/2`` on ``n``, at ``τ̂``; ``σ_xy`` from the pairs
whose ends are in steady straight driving or standstill (command unchanged for
:data:`CALM_HOLD` s, no turn) when there are :data:`PAIRS_MIN` of them: in a skid turn or an
acceleration the wheel odometry slips, and that inflated ``σ̂_xy`` by 5 % in a test. A delay
is seen only when the turn rate changes between fixes: the excitation is the RMS change of
the gyro's rate across a pair.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.stats import chi2

from .chi import steady
from .estimate import Estimate, mean_interval, not_identifiable
from .log import Log

STILL_HOLD = 1.0  # s: after a stop the body still rocks on its tyres for a moment
STILL_MIN = 100  # samples
TAU_MAX = 0.5  # s, the latency grid's end
BOOTSTRAP = 400
PAIRS_MIN = 20
CALM_HOLD = 1.0  # s


def _chi2_sigma(s2: float, dof: int) -> tuple[float, float]:
    lo = math.sqrt(s2 * dof / chi2.ppf(0.975, dof))
    hi = math.sqrt(s2 * dof / chi2.ppf(0.025, dof))
    return lo, hi


def fit_gyro(log: Log, segments: list[int]) -> tuple[Estimate, Estimate]:
    """``(gyro_bias, gyro_noise_density)`` from the standstill samples."""
    still, diffs = [], []
    for s in segments:
        rows = log.rows(s)
        v, w = log["cmd_v"][rows], log["cmd_w"][rows]
        ok = steady(v, w, log.dt, STILL_HOLD) & (v == 0) & (w == 0)
        ok &= (np.abs(log["wheel_l"][rows]) < 0.02) & (np.abs(log["wheel_r"][rows]) < 0.02)
        g_s = log["gyro_z"][rows]
        still.append(g_s[ok])
        diffs.append(np.diff(g_s)[ok[1:] & ok[:-1]])  # consecutive still samples only
    g = np.concatenate(still) if still else np.zeros(0)
    dg = np.concatenate(diffs) if diffs else np.zeros(0)
    if len(g) < STILL_MIN:
        reason = (f"the robot never stood still long enough ({len(g)} samples with zero "
                  f"command held >= {STILL_HOLD:g} s and wheels stopped, {STILL_MIN} needed)")
        remedy = "stand still for >= 3 s (e.g. at the start of each segment), motors enabled"
        return (not_identifiable("gyro_bias", "rad/s", reason, remedy),
                not_identifiable("gyro_noise_density", "rad/s/sqrt(Hz)", reason, remedy))
    m, lo, hi = mean_interval(g)
    bias = Estimate("gyro_bias", "rad/s", m, lo, hi, "mean of the standstill gyro",
                    residuals=g - m, n=len(g))
    s2 = float(np.mean(dg**2)) / 2 * log.dt
    slo, shi = _chi2_sigma(s2, max(int(2 * len(dg) / 3), 1))
    noise = Estimate("gyro_noise_density", "rad/s/sqrt(Hz)", math.sqrt(s2), slo, shi,
                     "standstill differences: sqrt(h mean(dg^2)/2), chi-square interval on "
                     "2N/3 degrees of freedom", n=len(dg))
    return bias, noise


def _rot(th: np.ndarray, dx: np.ndarray, dy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``R(−θ) [dx, dy]``."""
    c, s = np.cos(th), np.sin(th)
    return c * dx + s * dy, -s * dx + c * dy


def _pairs(log: Log, segments: list[int], taus: np.ndarray):  # noqa: ANN202
    """Per pair and τ: the residuals ``(r_x, r_y, r_θ)`` (``(P, T)`` each) and the pairs'
    odometric velocity change."""
    rx, ry, rt, dv, calm = [], [], [], [], []
    for s in segments:
        rows = log.rows(s)
        t = log["t"][rows]
        fix = np.flatnonzero(np.isfinite(log["fix_x"][rows]))
        fix = fix[t[fix] - TAU_MAX >= t[0]]
        if len(fix) < 2:
            continue
        j0, j1 = fix[0:-1:2], fix[1::2]
        j0 = j0[:len(j1)]
        fx, fy, ft = (log[c][rows] for c in ("fix_x", "fix_y", "fix_th"))
        zx, zy = _rot(ft[j0], fx[j1] - fx[j0], fy[j1] - fy[j0])
        zt = ft[j1] - ft[j0]
        ox, oy, ot = (log[c][rows] for c in ("odom_x", "odom_y", "odom_th"))
        ta, tb = t[j0][:, None] - taus[None, :], t[j1][:, None] - taus[None, :]
        xa, xb = np.interp(ta, t, ox), np.interp(tb, t, ox)
        ya, yb = np.interp(ta, t, oy), np.interp(tb, t, oy)
        mx, my = _rot(np.interp(ta, t, ot), xb - xa, yb - ya)
        rx.append(zx[:, None] - mx)
        ry.append(zy[:, None] - my)
        g = log["gyro_z"][rows]
        thg = np.r_[0.0, np.cumsum(0.5 * (g[1:] + g[:-1]) * np.diff(t))]
        dg = np.interp(tb, t, thg) - np.interp(ta, t, thg)
        rt.append((zt[:, None] - dg + np.pi) % (2 * np.pi) - np.pi)
        dv.append(np.interp(t[j1], t, g) - np.interp(t[j0], t, g))
        v, w = log["cmd_v"][rows], log["cmd_w"][rows]
        quiet = steady(v, w, log.dt, CALM_HOLD) & (w == 0)
        calm.append(quiet[j0] & quiet[j1])
    if not rx:
        return None
    return (np.concatenate(rx), np.concatenate(ry), np.concatenate(rt), np.concatenate(dv),
            np.concatenate(calm))


def _argmin(cost: np.ndarray, taus: np.ndarray) -> float:
    i = int(np.argmin(cost))
    if 0 < i < len(taus) - 1:
        c0, c1, c2 = cost[i - 1:i + 2]
        den = c0 - 2 * c1 + c2
        if den > 0:
            return float(taus[i] + 0.5 * (c0 - c2) / den * (taus[1] - taus[0]))
    return float(taus[i])


def fit_localisation(log: Log, segments: list[int], seed: int = 0
                     ) -> tuple[Estimate, Estimate, Estimate, np.ndarray]:
    """``(fix_latency, fix_sigma_xy, fix_sigma_theta, cost(τ))``."""
    taus = np.arange(0.0, TAU_MAX + 1e-9, log.dt / 4)
    got = _pairs(log, segments, taus)
    n = 0 if got is None else len(got[0])
    if got is None or n < PAIRS_MIN:
        reason = f"{n} pairs of consecutive localisation poses, {PAIRS_MIN} needed"
        remedy = "log the localisation pose (fix_x, fix_y, fix_th) while driving, >= 10 s"
        return (not_identifiable("fix_latency", "s", reason, remedy),
                not_identifiable("fix_sigma_xy", "m", reason, remedy),
                not_identifiable("fix_sigma_theta", "rad", reason, remedy), np.zeros(0))
    rx, ry, rt, dv, calm = got
    per = rt**2
    cost = per.sum(axis=0)
    tau = _argmin(cost, taus)
    rng = np.random.default_rng(seed)
    boot = np.array([_argmin(per[rng.integers(0, n, n)].sum(axis=0), taus)
                     for _ in range(BOOTSTRAP)])
    lo, hi = (float(v) for v in np.percentile(boot, [2.5, 97.5]))
    k = int(np.argmin(np.abs(taus - tau)))
    excitation = float(np.sqrt(np.mean(dv**2)))
    if hi - lo > 0.2 or tau >= TAU_MAX - log.dt:
        lat = not_identifiable(
            "fix_latency", "s", f"the turn rate barely changed between fixes (RMS change "
            f"{excitation:.3g} rad/s over a pair), so a delay shifts nothing (bootstrap range "
            f"{lo:.3g}-{hi:.3g} s)",
            "start and stop turns (|cmd_w| >= 0.5 rad/s, both directions) while the "
            "localiser runs")
    else:
        lat = Estimate("fix_latency", "s", tau, min(lo, tau), max(hi, tau),
                       "heading of fix pairs against the integrated gyro, bootstrap over pairs",
                       residuals=rt[:, k], n=n)
    use = calm if calm.sum() >= PAIRS_MIN else np.ones(n, dtype=bool)
    s2 = float(np.mean(rx[use, k] ** 2 + ry[use, k] ** 2)) / 4
    slo, shi = _chi2_sigma(s2, 2 * int(use.sum()))
    sxy = Estimate("fix_sigma_xy", "m", math.sqrt(s2), slo, shi,
                   "pair differences against odometry"
                   + (", steady straight or still" if use is calm else "")
                   + ", chi-square interval", n=int(use.sum()))
    t2 = float(np.mean(rt[:, k] ** 2)) / 2
    tlo, thi = _chi2_sigma(t2, n)
    sth = Estimate("fix_sigma_theta", "rad", math.sqrt(t2), tlo, thi, sxy.method, n=n)
    return lat, sxy, sth, cost
