"""The physics engine's ground-truth disturbance ``d_true`` against a known external force.

On a frictionless floor (μ = 0) the wheels cannot push, so the whole commanded motion and a
force ``F`` (world frame) or yaw torque ``τ`` applied to the base through ``xfrc_applied``
appear in ``d_true``. What to expect, derived for MuJoCo's semi-implicit step of ``dt``: a
constant acceleration ``a = F/M`` gives the velocity ``a·n·dt`` after ``n`` steps and the
position ``a·dt²·n(n+1)/2``, so the mean velocity over a control period whose midpoint is
``t_mid`` is exactly ``a·(t_mid + dt/2)``. Hence, with the heading held (``τ = 0``)::

    d_true,k = a·(t_k − h/2 + dt/2) − T(θ) u_{k−1}

and the same with ``α = τ/I_zz`` on the heading channel. ``M`` and ``I_zz`` are the robot's
composite mass and yaw inertia about its centre of mass. The tolerance
is what is left: the contacts' vertical settling and the wheels' spin (gyroscopic) coupling,
bounded at 2 % of ``a`` (or ``α``) plus 1e-4.
"""

from __future__ import annotations

import numpy as np
import pytest

from atcr_mj import scenarios
from atcr_mj.engines.params import SimParams
from atcr_mj.engines.physics import PhysicsPlant
from atcr_mj.engines.readout import period_disturbance


def _plant():
    cfg = scenarios.get("tow_circle")
    cfg.trolleys, cfg.floor.mu = 0, 0.0
    plant = PhysicsPlant([SimParams.of(cfg)], stepper="data")
    plant.reset(np.array([[0.0, 0.0, 0.0]]))
    m, d = plant.stepper.models[0], plant.stepper.datas[0]
    base = plant.info.base_body_id
    bodies = [b for b in range(m.nbody) if m.body_rootid[b] == base]
    com = d.subtree_com[base]
    izz = 0.0  # composite yaw inertia about the vertical axis through the robot's CoM
    for b in bodies:
        R = d.ximat[b].reshape(3, 3)
        izz += (R @ np.diag(m.body_inertia[b]) @ R.T)[2, 2]
        izz += m.body_mass[b] * float(np.sum((d.xipos[b, :2] - com[:2]) ** 2))
    return cfg, plant, d, float(m.body_subtreemass[base]), izz


def _drive(plant, d, wrench, cfg, ticks=60):
    """Apply ``wrench`` to the base, vary the command every tick; return t, d_true, u_app."""
    d.xfrc_applied[plant.info.base_body_id] = wrench
    h = cfg.h
    t, dt_rec, u_rec = [], [], []
    for k in range(ticks):
        u = np.array([[0.3 + 0.2 * np.sin(0.7 * k), 0.4 * np.cos(0.5 * k)]])
        u_app = plant.apply(u, k * h)
        plant.advance(h)
        t.append((k + 1) * h)
        dt_rec.append(plant.d_true((k + 1) * h)[0].copy())
        u_rec.append(u_app[0].copy())  # acted over [t_k, t_{k+1}]
    return np.array(t), np.array(dt_rec), np.array(u_rec)


def test_a_known_force_appears_in_d_true_paired_with_the_input_that_acted():
    cfg, plant, d, mass, _ = _plant()
    F = np.array([12.0, -8.0])
    t, dtrue, u = _drive(plant, d, [F[0], F[1], 0, 0, 0, 0], cfg)
    h, dt = cfg.h, plant.stepper.models[0].opt.timestep
    a = F / mass
    assert abs(plant.q_true[0, 2]) < 1e-3  # no torque, no friction: the heading stays put
    expect = np.column_stack([a[0] * (t - h / 2 + dt / 2) - u[:, 0],
                              a[1] * (t - h / 2 + dt / 2), -u[:, 1]])
    tol = 0.02 * np.abs(a).max() + 1e-4
    err = np.abs(dtrue - expect)
    assert err[:, :2].max() < tol, err.max(axis=0)
    assert err[:, 2].max() < 1e-4
    # paired with the input of the tick before (the one that had not acted yet) it fails
    wrong = np.column_stack([a[0] * (t - h / 2 + dt / 2) - np.roll(u[:, 0], -1),
                             a[1] * (t - h / 2 + dt / 2), -np.roll(u[:, 1], -1)])[:-1]
    assert np.abs(dtrue[:-1] - wrong).max() > 10 * tol


def test_a_known_yaw_torque_appears_in_the_heading_channel():
    cfg, plant, d, _, izz = _plant()
    tau = 3.0
    t, dtrue, u = _drive(plant, d, [0, 0, 0, 0, 0, tau], cfg, ticks=40)
    h, dt = cfg.h, plant.stepper.models[0].opt.timestep
    alpha = tau / izz
    expect = alpha * (t - h / 2 + dt / 2) - u[:, 1]
    assert np.abs(dtrue[:, 2] - expect).max() < 0.02 * alpha + 1e-4


@pytest.mark.parametrize("dtheta", [0.0, 1e-9, 0.3, -2.0])
def test_period_disturbance_is_the_exact_mean_for_a_linear_heading(dtheta):
    """``(1/h)∫T(θ(t))dt·u`` against a fine quadrature, for a heading linear in t."""
    h, v, w = 0.01, 0.7, -0.2
    q0 = np.array([[1.0, -2.0, 0.4]])
    q1 = q0 + np.array([[0.01, 0.003, dtheta]])
    s = np.linspace(0, 1, 20001)
    th = q0[0, 2] + dtheta * s
    mean_c, mean_s = np.trapezoid(np.cos(th), s), np.trapezoid(np.sin(th), s)
    got = period_disturbance(q0, q1, np.array([[v, w]]), h)[0]
    want = (q1 - q0)[0] / h - np.array([v * mean_c, v * mean_s, w])
    np.testing.assert_allclose(got, want, atol=1e-9)
