"""Effort and smoothness metrics (metrics.compute): hand-computed values on synthetic traces,
and finite positive values on a short physics run."""

from __future__ import annotations

import math

import numpy as np
import pytest

from atcr_mj import metrics
from atcr_mj.trace import Trace

H, K = 0.01, 501  # t = 0 … 5 s
T = H * (K - 1)


def synthetic(u: np.ndarray, physics: bool = False, **extra: np.ndarray) -> Trace:
    """A one-run trace with zero error and estimation error, commanded = applied = ``u``."""
    t = np.arange(K) * H
    z3 = np.zeros((K, 1, 3))
    data = {"e": z3, "bound": np.ones((K, 1, 3)), "d_hat": z3, "d_true": z3,
            "u": u[:, None], "u_applied": u[:, None]}
    data.update({k: v[:, None] for k, v in extra.items()})
    return Trace(t, data)


def test_constant_command_integrals():
    v, w = 0.5, -0.3
    u = np.tile([v, w], (K, 1))
    m = metrics.compute(synthetic(u), 1.0, 0.1)
    eff, sm = m["effort"], m["smoothness"]
    assert eff["v2_integral"] == pytest.approx(v**2 * T, rel=1e-12)
    assert eff["w2_integral"] == pytest.approx(w**2 * T, rel=1e-12)
    assert eff["u2_integral"] == pytest.approx((v**2 + w**2) * T, rel=1e-12)
    assert sm == {"omega_tv": 0.0, "mean_abs_domega_dt": 0.0}
    assert "torque_rms" not in eff and "motor_energy" not in eff  # kinematic: no wheels


def test_omega_ramp_and_chatter():
    t = np.arange(K) * H
    u = np.column_stack([np.zeros(K), 2.0 * t])  # ω ramps 0 → 10 rad/s at 2 rad/s²
    sm = metrics.compute(synthetic(u), 1.0, 0.1)["smoothness"]
    assert sm["omega_tv"] == pytest.approx(2.0 * T, rel=1e-9)
    assert sm["mean_abs_domega_dt"] == pytest.approx(2.0, rel=1e-9)
    # held ω: ∫(2t)² dt with ω_k held over [t_k, t_k+1): 4 h³ Σ k² (k < K-1)
    w2 = metrics.compute(synthetic(u), 1.0, 0.1)["effort"]["w2_integral"]
    assert w2 == pytest.approx(4 * H**3 * sum(k * k for k in range(K - 1)), rel=1e-9)
    u = np.column_stack([np.zeros(K), np.where(np.arange(K) % 2, 1.0, -1.0)])  # ±1 chatter
    sm = metrics.compute(synthetic(u), 1.0, 0.1)["smoothness"]
    assert sm["omega_tv"] == pytest.approx(2.0 * (K - 1))
    assert sm["mean_abs_domega_dt"] == pytest.approx(2.0 / H)


def test_wheel_torque_energy_and_accel():
    tau = np.tile([1.0, -2.0, 3.0, -4.0], (K, 1))
    ws = np.tile([2.0, 2.0, -1.0, 0.5], (K, 1))
    ws[K // 2:, 0] += 0.3  # one step of 0.3 rad/s on wheel 0
    m = metrics.compute(synthetic(np.zeros((K, 2)), torque=tau, wheel_speed=ws), 1.0, 0.1)
    eff = m["effort"]
    assert eff["torque_rms"] == pytest.approx(math.sqrt((1 + 4 + 9 + 16) / 4))
    # |τω| = 2 + 4 + 3 + 2 = 11 W, plus 0.3 W on wheel 0 after the step (trapezoid: half a
    # period at the step)
    n_after = K - K // 2
    expect = 11.0 * T + 0.3 * H * (n_after - 1 + 0.5)
    assert eff["motor_energy"] == pytest.approx(expect, rel=1e-12)
    assert m["smoothness"]["peak_wheel_accel"] == pytest.approx(0.3 / H)


def test_physics_run_is_finite_and_positive():
    from atcr_mj import scenarios
    from atcr_mj.run import run

    cfg = scenarios.get("tow_circle")
    cfg.duration = 2.0
    m = run(cfg).metrics
    vals = [*m["effort"].values(), *m["smoothness"].values()]
    assert set(m["effort"]) == {"u2_integral", "v2_integral", "w2_integral", "torque_rms",
                                "motor_energy"}
    assert set(m["smoothness"]) == {"omega_tv", "mean_abs_domega_dt", "peak_wheel_accel"}
    assert all(math.isfinite(v) and v > 0 for v in vals), m["effort"] | m["smoothness"]
