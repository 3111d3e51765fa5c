"""(c): the naive loop — one ``MjData`` and ``N = 1`` controller, observer and mapper per
simulation, stepped one by one in Python."""

from __future__ import annotations

import math

import numpy as np

from ..config import ScenarioConfig
from ..control.kinematics import unwrap_towards
from ..factory import make_controller, make_funnel, make_observer, make_reference
from ..run import initial_state
from .common import Clock, compile_scenes, make_mapper, substeps, ticks


def naive_loop(cfgs: list[ScenarioConfig]) -> dict[str, float]:
    """(c): the loop a user writes — per tick, per simulation, its own N = 1 objects."""
    import mujoco

    from ..engines.readout import yaw_of_quat  # MuJoCo: when a physics run needs it

    clock = Clock()
    n, c0 = len(cfgs), cfgs[0]
    scenes = compile_scenes(cfgs)
    models = [s.model for s in scenes]
    datas = [s.make_data() for s in scenes]
    info = scenes[0].info
    reference, funnel = make_reference(c0), make_funnel(c0)
    ctrls = [make_controller(c, funnel) for c in cfgs]
    obs = [make_observer(c) for c in cfgs]
    maps = [make_mapper(c, s.info) for c, s in zip(cfgs, scenes, strict=True)]
    q0 = [initial_state(c, ctrls[i], reference) for i, c in enumerate(cfgs)]
    for i in range(n):
        ctrls[i].reset(q0[i])
        obs[i].reset(q0[i])
    adr = {k: (info.sensor_adr[k], info.sensor_adr[k] + info.sensor_dim[k])
           for k in ("base_pos", "base_quat", "base_linvel", "base_gyro")}
    act, wdof = np.asarray(info.wheel_actuator_ids), np.asarray(info.wheel_dof_adrs)
    trol = np.asarray(info.trolley_body_ids)
    nstep, K = substeps(c0, models[0]), ticks(c0)
    nq = models[0].nq
    rec = {name: np.full((K + 1, n) + shape, np.nan) for name, shape in (
        ("q", (3,)), ("p_ref", (2,)), ("phi", ()), ("e", (3,)), ("u", (2,)),
        ("u_applied", (2,)), ("d_true", (3,)), ("d_hat", (3,)), ("wheel_speed", (4,)),
        ("wheel_cmd", (4,)), ("torque", (4,)), ("qpos", (nq,)), ("trolley_xy", (len(trol), 2)))}
    theta = [float(q[0, 2]) for q in q0]
    u_app = [np.zeros((1, 2)) for _ in range(n)]
    step = mujoco.mj_step
    clock.setup_done()
    for k in range(K + 1):
        t = k * c0.h
        ref = reference.sample(t)
        for i in range(n):
            d = datas[i]
            sd = d.sensordata
            pos = sd[adr["base_pos"][0]:adr["base_pos"][1]]
            theta[i] = float(unwrap_towards(yaw_of_quat(sd[adr["base_quat"][0]:
                                                           adr["base_quat"][1]]), theta[i]))
            q = np.array([[pos[0], pos[1], theta[i]]])
            d_hat, d_hat_dot = obs[i].update(q, u_app[i])
            out = ctrls[i](t, q, ref, d_hat, d_hat_dot)
            wheel, u_app[i], _, _ = maps[i](out.u)
            d.ctrl[act] = wheel[0]
            vel = sd[adr["base_linvel"][0]:adr["base_linvel"][1]]
            wz = sd[adr["base_gyro"][0] + 2]
            v, w = u_app[i][0]
            r = rec
            r["q"][k, i] = q[0]
            r["p_ref"][k, i] = ref.p[0]
            r["phi"][k, i] = out.phi[0]
            r["e"][k, i] = out.e[0]
            r["u"][k, i] = out.u[0]
            r["u_applied"][k, i] = u_app[i][0]
            r["d_true"][k, i] = (vel[0] - v * math.cos(theta[i]),
                                 vel[1] - v * math.sin(theta[i]), wz - w)
            r["d_hat"][k, i] = d_hat[0]
            r["wheel_speed"][k, i] = d.qvel[wdof]
            r["wheel_cmd"][k, i] = wheel[0]
            r["torque"][k, i] = d.actuator_force[act]
            r["qpos"][k, i] = d.qpos
            r["trolley_xy"][k, i] = d.xpos[trol, :2]
            if k < K:
                step(models[i], d, nstep=nstep)
    return clock.result()
