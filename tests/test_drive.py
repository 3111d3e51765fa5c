"""Wheel drive: derived armature, PI speed loop, torque limit, anti-windup."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from atcr_mj.calibrate import coulomb_chi, coulomb_track_factor
from atcr_mj.world.floor import FloorConfig
from atcr_mj.world.robot import (
    GEAR_EFFICIENCY,
    MOTOR_RATED_SPEED,
    MOTOR_RATED_TORQUE,
    RobotConfig,
    clamp_speed_integrators,
)
from atcr_mj.world.scene import build_scene


def _lifted(cfg: RobotConfig | None = None):
    """Scene with the base welded in the air (wheels free): (model, data, info)."""
    scene = build_scene(cfg or RobotConfig())
    m, info = scene.model, scene.info
    m.opt.gravity[:] = 0.0
    d = scene.make_data()
    d.qpos[info.base_qpos_adr + 2] += 0.2  # off the floor
    mujoco.mj_forward(m, d)
    return m, d, info


def _run(m, d, info, u, load, seconds, clamp: RobotConfig | None = None):
    """Command ``u`` on all wheels, apply ``load`` N·m against the wheels; record wheel fl."""
    act, dof = np.asarray(info.wheel_actuator_ids), list(info.wheel_dof_adrs)
    qadr = list(info.wheel_qpos_adrs)
    w, tau = [], []
    for k in range(int(round(seconds / m.opt.timestep))):
        d.ctrl[act] = u
        d.qfrc_applied[dof] = load
        d.qvel[info.base_dof_adr:info.base_dof_adr + 6] = 0.0  # hold the base
        mujoco.mj_step(m, d)
        if clamp is not None and k % 5 == 4:  # the engine's control tick (5 substeps)
            d.act[act] = clamp_speed_integrators(d.act[act], d.qpos[qadr], u, clamp.speed_kp,
                                                 clamp.speed_ki, clamp.wheel_torque_limit)
        w.append(d.qvel[dof[0]])
        tau.append(d.actuator_force[act[0]])
    return np.array(w), np.array(tau)


def test_armature_is_derived_from_gear_ratio_and_rotor_inertia():
    cfg = RobotConfig(gear_ratio=20.0, rotor_inertia=3e-5, gearbox_inertia=1e-6)
    m, info = build_scene(cfg).model, build_scene(cfg).info
    assert np.allclose(m.dof_armature[list(info.wheel_dof_adrs)], 20.0**2 * (3e-5 + 1e-6))
    base = RobotConfig()
    m0, i0 = build_scene(base).model, build_scene(base).info
    assert np.allclose(m0.dof_armature[list(i0.wheel_dof_adrs)],
                       base.gear_ratio**2 * (base.rotor_inertia + base.gearbox_inertia))
    # the limits at the defaults are the motor's rated torque/speed through the gearbox
    assert base.wheel_torque_limit == pytest.approx(
        base.gear_ratio * MOTOR_RATED_TORQUE * GEAR_EFFICIENCY, abs=1e-3)
    assert base.wheel_speed_limit == pytest.approx(MOTOR_RATED_SPEED / base.gear_ratio, abs=1e-3)


def test_pi_has_zero_steady_state_error_under_a_constant_load():
    m, d, info = _lifted()
    w, tau = _run(m, d, info, 10.0, -6.0, 2.0)
    assert abs(w[-1] - 10.0) < 1e-4  # a P-only servo with kv 50 would droop 0.12 rad/s
    assert tau[-1] == pytest.approx(6.0 + 0.01 * 10.0, abs=1e-3)  # load + bearing damping


def test_torque_saturates_at_the_limit():
    cfg = RobotConfig()
    m, d, info = _lifted(cfg)
    w, tau = _run(m, d, info, 10.0, -30.0, 0.5)  # load beyond the drive's 13.75 N·m
    assert np.abs(tau).max() <= cfg.wheel_torque_limit + 1e-9
    assert tau[-1] == pytest.approx(cfg.wheel_torque_limit)
    assert w[-1] < 0  # the load wins


def test_anti_windup_recovers_without_a_large_overshoot():
    cfg = RobotConfig()
    out = {}
    for name, clamp in (("clamped", cfg), ("wound", None)):
        m, d, info = _lifted(cfg)
        _run(m, d, info, 10.0, 0.0, 0.5, clamp)
        _run(m, d, info, 10.0, -20.0, 0.5, clamp)  # saturated: the wheel falls behind
        w, _ = _run(m, d, info, 10.0, 0.0, 1.0, clamp)
        out[name] = w
    assert out["clamped"].max() < 10.0 * 1.2  # 15 % measured (clamp at the 10 ms tick)
    assert abs(out["clamped"][-1] - 10.0) < 1e-3
    assert out["wound"].max() > 15.0  # without the clamp the integral overshoots


def test_clamp_moves_only_the_activations_beyond_the_torque_limit():
    """``q* − q`` is clamped to ``[(Kp ω* − τ)/Ki, (Kp ω* + τ)/Ki]`` with per-simulation
    gains ``(n, 1)``; an activation inside its band is returned bit for bit, NaN stays."""
    q = np.array([[1.0, 2.0, 3.0, 4.0], [0.0, 0.0, 0.0, 0.0]])
    cmd = np.array([[2.0, 2.0, 2.0, 2.0], [1.0, -1.0, 0.0, 0.0]])
    kp, ki, tau = np.array([[2.0], [4.0]]), np.array([[4.0], [8.0]]), np.array([[8.0], [4.0]])
    act = np.array([[10.0, 2.7, -5.0, 4.5], [1.0, -1.0, 0.3, np.nan]])
    got = clamp_speed_integrators(act, q, cmd, kp, ki, tau)
    # row 0: centre q + 1, half 2; row 1: centre q ± 0.5, half 0.5
    assert np.array_equal(got[0], [4.0, 2.7, 2.0, 4.5])
    assert np.array_equal(got[1, :3], [1.0, -1.0, 0.3])
    assert np.isnan(got[1, 3])
    assert got is not act and act[0, 0] == 10.0  # a new array


def test_stable_with_implicitfast_at_2ms():
    m, d, info = _lifted()
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    assert m.opt.timestep == pytest.approx(0.002)
    w, _ = _run(m, d, info, 18.0, 0.0, 1.0)
    assert np.all(np.isfinite(w)) and abs(w[-1] - 18.0) < 1e-3
    assert w.max() < 18.0 * 1.05


def test_coulomb_prediction_for_the_scene_geometry():
    info = build_scene().info
    chi = coulomb_track_factor(info.wheelbase, info.track)
    assert chi == pytest.approx(1 + (0.30 / 0.38) ** 2)
    assert chi == pytest.approx(1.62, abs=0.005)
    assert coulomb_chi(0.3, 1.0, info.wheelbase, info.track) == pytest.approx(chi, rel=1e-3)


@pytest.mark.parametrize("mu", [0.5])
def test_braking_from_1_m_s_stops_in_v2_over_2_mu_g(mu):
    scene = build_scene(RobotConfig(), None, FloorConfig(mu=mu), 0)
    m, info = scene.model, scene.info
    d = scene.make_data()
    ids, r = np.asarray(info.wheel_actuator_ids), info.wheel_radius
    while d.time < 3.0:
        d.ctrl[ids] = min(1.0, 0.5 * d.time) / r
        mujoco.mj_step(m, d)
    x0, v0 = d.qpos[info.base_qpos_adr], d.qvel[info.base_dof_adr]
    d.ctrl[ids] = 0.0
    for _ in range(1500):
        mujoco.mj_step(m, d)
    dist = d.qpos[info.base_qpos_adr] - x0
    assert dist == pytest.approx(v0**2 / (2 * mu * 9.81), rel=0.05)
