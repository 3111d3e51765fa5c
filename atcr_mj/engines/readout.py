"""The physics plant's per-tick math, as numba kernels over the batch's rows.

What :class:`~atcr_mj.engines.physics.PhysicsPlant` derives from MuJoCo's state each control
tick (the formulas are its module docstring's): the true pose with the heading unwrapped,
the body yaw rate and velocity, the wheel speeds, torques, angles and longitudinal slip
ratios (:func:`read_rows`); after each period, in one call, that reading, the anti-windup
clamp of the harness drive's speed integrators and the period's ``d_true``
(:func:`after_step`, with the fault screen's count, :func:`_suspect_count`); and the
extras that need the tick's applied input (:func:`extras_into`). Each writes into buffers the
plant holds (a returned array costs ~0.5 µs to box; issue 27), so a tick allocates nothing
here. MuJoCo itself is not called: the kernels read the steppers' arrays.

>>> import numpy as np
>>> from atcr_mj.engines.readout import period_disturbance
>>> q0, q1 = np.zeros((1, 3)), np.array([[0.01, 0.0, 0.0]])      # 1 cm straight in 10 ms
>>> period_disturbance(q0, q1, np.array([[1.0, 0.0]]), 0.01)     # as commanded: no disturbance
array([[0., 0., 0.]])
"""

from __future__ import annotations

import numpy as np

from ..control.compiled import kernel, ufunc_of
from ..control.kinematics import unwrap_1
from ..world.couplings import hitch_rows
from ..world.robot import clamp_integrator_1

Array = np.ndarray


@kernel(inline="always")
def yaw_1(w: float, x: float, y: float, z: float) -> float:
    """Yaw of the quaternion ``[w, x, y, z]`` (the scalar kernel of :func:`yaw_of_quat`)."""
    return np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def yaw_of_quat(q: Array) -> Array:
    """Yaw of quaternions ``[w, x, y, z]`` (…, 4)."""
    q = np.asarray(q, dtype=float)
    return ufunc_of(yaw_1, "float64(float64, float64, float64, float64)")(
        q[..., 0], q[..., 1], q[..., 2], q[..., 3])


def period_disturbance(q0: Array, q1: Array, u: Array, h: float) -> Array:
    """Mean lumped disturbance ``(1/h)∫(q̇ − T(θ)u) dt`` over one period with θ linear in t.

    ``q0``, ``q1`` (N, 3) are the poses at the period's ends, ``u`` (N, 2) the input held
    over it. ``(1/h)∫cos θ dt = cos θ̄ · sinc(Δθ/2)`` and likewise for sin (module docstring).
    """
    return _period(np.asarray(q0, dtype=float), np.asarray(q1, dtype=float),
                   np.asarray(u, dtype=float), float(h))


@kernel
def _period(q0, q1, u, h):  # noqa: ANN001, ANN202
    """:func:`period_disturbance` of every row."""
    out = np.empty((q0.shape[0], 3))
    _period_into(q0, q1, u, h, out)
    return out


@kernel(inline="always")
def _period_into(q0, q1, u, h, out):  # noqa: ANN001, ANN202
    """:func:`_period` into ``out`` (N, 3)."""
    for i in range(q0.shape[0]):
        dth = q1[i, 2] - q0[i, 2]
        mid = q0[i, 2] + 0.5 * dth
        y = np.pi * (dth / (2 * np.pi))  # np.sinc(x) = sin(πx)/(πx), x = Δθ/(2π)
        if y == 0.0:
            y = 2.220446049250313e-16  # np.sinc's guard at x = 0 (float64 eps)
        s = np.sin(y) / y * u[i, 0]
        out[i, 0] = (q1[i, 0] - q0[i, 0]) / h - np.cos(mid) * s
        out[i, 1] = (q1[i, 1] - q0[i, 1]) / h - np.sin(mid) * s
        out[i, 2] = dth / h - u[i, 1]


@kernel
def read_rows(qpos, qvel, force, adr, wk, theta, wq,  # noqa: ANN001, ANN202
               q, rate, vb, speed, torque, slip, angle):
    """The plant's per-row reading of a stepped state, into the plant's buffers.

    ``adr`` = ``[base qpos adr, base dof adr, W wheel dof adrs, W wheel actuator ids]``,
    ``wk`` = ``[wheel radius, W lateral wheel positions y_w]``, ``wq`` the wheels' qpos
    adrs; ``theta`` (the unwrapped heading) is advanced in place. Writes the true pose ``q``
    (N, 3), the body yaw rate (N,), the body-frame base velocity (N, 2), the wheel speeds,
    actuator forces, longitudinal slip ratios and wheel angles (N, W) (module docstring).
    """
    n, nw = qpos.shape[0], wk.shape[0] - 1
    a, d, r = adr[0], adr[1], wk[0]
    for i in range(n):
        yaw = yaw_1(qpos[i, a + 3], qpos[i, a + 4], qpos[i, a + 5], qpos[i, a + 6])
        th = unwrap_1(yaw, theta[i])  # the continuous heading
        theta[i] = th
        q[i, 0], q[i, 1], q[i, 2] = qpos[i, a], qpos[i, a + 1], th
        rate[i] = qvel[i, d + 5]  # free joint: body-frame angular velocity
        vx, vy = qvel[i, d], qvel[i, d + 1]  # world-frame linear velocity of the base origin
        c, sn = np.cos(th), np.sin(th)
        vb[i, 0], vb[i, 1] = c * vx + sn * vy, -sn * vx + c * vy
        for j in range(nw):
            speed[i, j] = qvel[i, adr[2 + j]]
            torque[i, j] = force[i, adr[2 + nw + j]]
            angle[i, j] = qpos[i, wq[j]]
            rw = r * speed[i, j]
            v_w = vb[i, 0] - rate[i] * wk[1 + j]  # the contact point's speed
            den = max(max(np.abs(rw), np.abs(v_w)), 0.05)
            slip[i, j] = (rw - v_w) / den


@kernel
def after_step(qpos, qvel, force, act, adr, wk, theta, wq, q_prev, u, h,  # noqa: ANN001, ANN202
                clamp, act_cols, cmd, kp, ki, limit, alive,
                q, rate, vb, speed, torque, slip, angle, d_true,
                warnings, warn0, warn_cols, xmat, xpos, hit):
    """One control period's reading (:func:`read_rows`, into the buffers ``q`` … ``angle``),
    the anti-windup clamp of the live rows' speed integrators written into ``act`` in place
    (``clamp``: the harness drive; :func:`~atcr_mj.world.robot.clamp_integrator_1` per
    wheel) and ``d_true`` of the period from ``q_prev`` under ``u`` (:func:`_period`);
    returns the number of live runs with a possible fault (:func:`_suspect_count`)."""
    read_rows(qpos, qvel, force, adr, wk, theta, wq, q, rate, vb, speed, torque, slip, angle)
    if clamp:
        for i in range(qpos.shape[0]):
            if alive[i]:
                for j in range(act_cols.shape[0]):
                    c = act_cols[j]
                    act[i, c] = clamp_integrator_1(act[i, c], angle[i, j], cmd[i, j], kp[i, 0],
                                                   ki[i, 0], limit[i, j])
    _period_into(q_prev, q, u, h, d_true)
    return _suspect_count(qpos, qvel, warnings, warn0, warn_cols, xmat, xpos, alive, hit)


@kernel
def extras_into(rate, u_app, limited, torque, torque_limit, sd, hitch_cols, hitch_k,  # noqa: ANN001
            xpos, trolleys, ratio, sat, hitch, trolley_xy):  # noqa: ANN202
    """The per-tick extras that need this tick's applied input, into their buffers: measured
    / applied ω where ``|ω_app| > 0.1`` (NaN elsewhere), the saturation flag (the mapper
    limited the command, or a wheel's torque is at 99 % of its limit), the hitch force
    (:func:`~atcr_mj.world.couplings.hitch_rows`) and the trolleys' ``(x, y)``."""
    n, nw = torque.shape
    for i in range(n):
        w = u_app[i, 1]
        ratio[i] = rate[i] / w if np.abs(w) > 0.1 else np.nan
        hit = limited[i]
        for j in range(nw):
            hit = hit or np.abs(torque[i, j]) >= 0.99 * torque_limit[i, j]
        sat[i] = 1.0 if hit else 0.0
        for j in range(trolleys.shape[0]):
            trolley_xy[i, j, 0] = xpos[i, trolleys[j], 0]
            trolley_xy[i, j, 1] = xpos[i, trolleys[j], 1]
    hitch_rows(sd, hitch_cols, hitch_k, hitch)


@kernel
def suspect_rows(qpos, qvel, grew_now, warn0, cols, zz_mat, z_pos, alive):  # noqa: ANN001, ANN202
    """Rows of live runs with a possible fault (:func:`_suspect_count`), which
    :meth:`~atcr_mj.engines.physics.PhysicsPlant.fault` names."""
    hit = np.zeros(qpos.shape[0], dtype=np.bool_)
    _suspect_count(qpos, qvel, grew_now, warn0, cols, zz_mat, z_pos, alive, hit)
    return np.nonzero(hit)[0]


@kernel(inline="always")
def _suspect_count(qpos, qvel, grew_now, warn0, cols, zz_mat, z_pos, alive,  # noqa: ANN001
                   hit):  # noqa: ANN202
    """How many live runs have a possible fault, each marked in ``hit``: a non-finite state,
    a grown warning counter of ``cols``, base ``zz < 0.5`` (tilted) or base height > 0.5 m."""
    count = 0
    for i in range(qpos.shape[0]):
        hit[i] = False
        if not alive[i]:
            continue
        bad = zz_mat[i, 8] < 0.5 or z_pos[i, 2] > 0.5
        for j in range(qpos.shape[1]):
            bad = bad or not np.isfinite(qpos[i, j])
        for j in range(qvel.shape[1]):
            bad = bad or not np.isfinite(qvel[i, j])
        for w in cols:
            bad = bad or grew_now[i, w] - warn0[i, w] > 0
        hit[i] = bad
        count += bad
    return count
