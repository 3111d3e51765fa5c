"""The MuJoCo engine: real slip, the calibrated mapper, the closed loop (short runs)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from atcr_mj import scenarios
from atcr_mj.calibrate import drive
from atcr_mj.control.mapper import WheelMapper, chi_of_mu
from atcr_mj.run import run
from atcr_mj.world.assets import load_calibration


def _mapper(accel=40.0, speed=18.75, chi=2.0):
    m = WheelMapper(0.08, 0.38, chi, speed, accel, 0.01)
    m.reset(1)
    return m


def test_mapper_preserves_curvature_under_speed_saturation():
    m = _mapper(accel=1e9)
    u = np.array([[3.0, 2.0]])  # far beyond 1.5 m/s wheel speed
    wheel, u_app, limited, kept = m(u)
    assert limited[0] and kept[0]
    assert np.abs(wheel).max() == pytest.approx(18.75)
    assert u_app[0, 1] / u_app[0, 0] == pytest.approx(2.0 / 3.0)


@settings(max_examples=200, deadline=None)
@given(v=st.floats(-3, 3), w=st.floats(-6, 6), pl=st.floats(-18, 18), pr=st.floats(-18, 18))
def test_mapper_respects_limits_and_keeps_curvature_when_it_can(v, w, pl, pr):
    m = _mapper()
    m.prev = np.array([[pl, pr]])
    wheel, u_app, limited, kept = m(np.array([[v, w]]))
    assert np.all(np.abs(wheel) <= 18.75 + 1e-9)
    assert np.all(np.abs(wheel[0, :2] - [pl, pr]) <= 0.4 + 1e-9)  # 40 rad/s² · 10 ms
    if kept[0] and abs(v) > 1e-6 and abs(u_app[0, 0]) > 1e-9:
        assert u_app[0, 1] / u_app[0, 0] == pytest.approx(w / v, rel=1e-6, abs=1e-9)


def test_mapper_rate_limits_each_wheel_when_no_scale_keeps_the_curvature():
    """Reversing a turn faster than the acceleration allows: every wheel moves by h a_max
    towards its command on its own (kept False), and u_applied is what that means."""
    m = _mapper()  # chi 2, b 0.38, r 0.08: u = (0, 2) asks for sides [-9.5, 9.5]
    m.prev = np.array([[5.0, -5.0]])  # turning the other way
    wheel, u_app, limited, kept = m(np.array([[0.0, 2.0]]))
    assert not kept[0] and limited[0]
    assert wheel[0] == pytest.approx([4.6, -4.6, 4.6, -4.6], abs=1e-12)  # 5 -+ 0.4
    assert u_app[0] == pytest.approx([0.0, 0.08 * -9.2 / 0.76], abs=1e-12)
    assert np.array_equal(m.prev, [[wheel[0, 0], wheel[0, 1]]])


def test_mapper_rows_are_bit_identical_to_single_rows():
    """The kernel is a loop over the rows: a row's floats do not depend on the batch (both
    branches, a per-run chi), and sides/unicycle invert each other."""
    rng = np.random.default_rng(3)
    n = 64
    u = rng.normal(0.0, 1.5, (n, 2))
    prev = rng.normal(0.0, 12.0, (n, 2))
    chi = rng.uniform(1.0, 2.0, n)
    batch = WheelMapper(0.08, 0.38, chi, 18.75, 40.0, 0.01)
    batch.reset(n)
    batch.prev = prev.copy()
    out = batch(u)
    assert 0 < out[3].sum() < n  # both the kept and the fallback branch
    for i in range(n):
        one = WheelMapper(0.08, 0.38, chi[i], 18.75, 40.0, 0.01)
        one.reset(1)
        one.prev = prev[i : i + 1].copy()
        for got, row in zip(one(u[i : i + 1]), out, strict=True):
            assert np.array_equal(got[0], row[i])
    assert np.allclose(batch.unicycle(batch.sides(u)), u, rtol=1e-12, atol=1e-12)


def test_skid_steer_turns_slower_than_the_ideal_track_commands():
    """Real slip: with the ideal track the yaw rate falls well short of the command."""
    v_a, w_a = drive(0.8, 0.3, 1.0, chi=1.0, seconds=3.0)
    assert w_a / 1.0 < 0.9
    assert v_a == pytest.approx(0.3, abs=0.02)


def test_calibrated_track_factor_restores_the_yaw_rate():
    cal = load_calibration()
    assert cal is not None, "models/calibration.json missing: run atcr-mj calibrate --install"
    chi = float(chi_of_mu(0.5, cal))
    _, w_ideal = drive(0.5, 0.3, 0.8, chi=1.0, seconds=3.0)
    _, w_cal = drive(0.5, 0.3, 0.8, chi=chi, seconds=3.0)
    assert abs(w_cal / 0.8 - 1) < 0.1 < abs(w_ideal / 0.8 - 1)


@pytest.fixture(scope="module")
def turn_run():
    """PPC+ASMDOB on a short tow_circle with the ideal track (no calibration)."""
    cfg = scenarios.get("tow_circle")
    cfg.duration = 8.0
    cfg.mapper.track_factor = 1.0
    return run(cfg)


def test_slip_is_recorded_and_visible_in_turns(turn_run):
    tr, m = turn_run.trace, turn_run.metrics
    for key in ("slip_long", "lateral_vel", "yaw_rate_ratio", "torque", "wheel_speed",
                "d_true", "qpos"):
        assert key in tr.data
    assert m["slip"]["longitudinal_mean"] > 0.01
    assert m["slip"]["lateral_mean"] > 1e-3
    assert 0 <= m["saturation_fraction"] <= 1
    assert m["realtime_factor"] > 0


def test_controller_sees_the_estimate_and_metrics_grade_the_truth(turn_run):
    """Realistic sensing: q_est differs from q by the localisation error (cm, not m), e is the
    true pose's error, e_est the controller's, and the metrics read the true one."""
    from atcr_mj.control.kinematics import wrap_angle

    tr, m = turn_run.trace, turn_run.metrics
    q, q_est = tr["q"][:, 0], tr["q_est"][:, 0]
    e = np.column_stack([q[:, :2] - tr["p_ref"][:, 0], wrap_angle(q[:, 2] - tr["phi"][:, 0])])
    np.testing.assert_allclose(tr["e"][:, 0], e, atol=1e-12)
    assert not np.allclose(tr["e_est"][:, 0], tr["e"][:, 0])
    assert m["error"]["x"]["max"] == pytest.approx(np.abs(e[:, 0]).max())
    loc = m["localization"]
    assert 0.002 < loc["rmse_xy"] < 0.03  # fixes of sigma 1.5 cm fused with odometry
    assert loc["rmse_xy"] == pytest.approx(np.sqrt(np.mean(np.sum((q_est - q)[:, :2] ** 2, 1))))
    assert np.all(np.linalg.eigvalsh(tr["q_est_cov"][1:, 0]) > 0)  # a covariance, every tick
    assert m["hitch_force"]["peak"] > m["hitch_force"]["mean"] > 0  # three trolleys in tow


def test_straight_driving_has_a_small_lumped_disturbance():
    """A property of the plant: perfect sensing, so that the command is smooth (with the
    estimate's 10 Hz fix corrections in the loop, d_true also holds the wheel drives' lag
    behind a command that changes every tick)."""
    cfg = scenarios.get("friction_step")
    cfg.floor.mu_step_time = -1.0
    cfg.duration = 6.0
    cfg.sensing.mode = "perfect"
    res = run(cfg)
    t = res.trace.t
    cruise = (t > 3.0) & (t < 6.0)  # on the 8 m straight, after the start-up
    d = res.trace["d_true"][cruise, 0, :2]
    assert np.abs(d).max() < 0.02


def test_ice_stress_reports_the_broken_funnel_without_crashing():
    cfg = scenarios.get("ice_stress")
    cfg.duration = 6.0
    m = run(cfg).metrics
    assert m["status"] == "funnel_violated"
    assert m["funnel"]["first_violation_s"] is not None


def _saturating_run():
    """The paper's circle on the physics robot: its 4 m/s start saturates the wheels."""
    from atcr_mj.cli import build_parser, resolve

    cfg = resolve(build_parser().parse_args(["run", "paper_circle", "--engine", "mujoco",
                                             "--set", "duration=4"]))
    return run(cfg)


def test_observer_sees_the_applied_input_so_it_does_not_wind_up(monkeypatch):
    """Anti-windup: with the mapper saturating most of the time, the estimate stays within
    the true disturbance's size; fed the commanded input instead, it runs away."""
    ok = _saturating_run()
    assert ok.metrics["saturation_fraction"] > 0.3
    d_true_max = np.abs(ok.trace["d_true"][:, 0]).max()
    assert np.abs(ok.trace["d_hat"][:, 0]).max() < 1.5 * d_true_max

    from atcr_mj.engines.physics import PhysicsPlant

    apply = PhysicsPlant.apply
    monkeypatch.setattr(PhysicsPlant, "apply", lambda self, u, t: (apply(self, u, t), u)[1])
    wound = _saturating_run()
    assert np.abs(wound.trace["d_hat"][:, 0]).max() > 3 * np.abs(ok.trace["d_hat"][:, 0]).max()


def test_the_engine_applies_the_friction_step_at_its_time():
    from atcr_mj.engines.params import SimParams
    from atcr_mj.engines.physics import PhysicsPlant

    cfg = scenarios.get("friction_step")
    cfg.floor.mu_step_time = 0.05
    plant = PhysicsPlant([SimParams.of(cfg)])
    plant.reset(np.array([[0.0, 0.0, 0.0]]))
    ids = list(plant.info.floor_geom_ids)
    model = plant.stepper.models[0]
    plant.advance(cfg.h)
    assert np.allclose(model.geom_friction[ids, 0], 0.8)
    for _ in range(6):
        plant.advance(cfg.h)
    assert np.allclose(model.geom_friction[ids, 0], 0.2)
