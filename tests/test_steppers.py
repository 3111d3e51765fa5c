"""The physics plant's zero-copy tick (issue 27): the steppers hand out MuJoCo's own arrays,
the plant's kernels write into its buffers, the trace's time-only columns and true error are
formed once at the end — and none of it changes a trace.

Three code paths move the same runs: one ``MjData`` (live views: ``ctrl`` and the clamped
speed integrators written in place), ``N > 1`` ``MjData`` (stacked copies, written back with
``set_ctrl``/``set_act``) and ``mujoco.batch`` (live bound fields). Their traces must agree
bit for bit, run by run.
"""

from __future__ import annotations

import numpy as np
import pytest

from atcr_mj import scenarios
from atcr_mj.control.reference import RefSample
from atcr_mj.engines.base import pose_error, true_error
from atcr_mj.engines.params import SimParams
from atcr_mj.engines.physics import PhysicsPlant
from atcr_mj.engines.steppers import BatchStepper, DataStepper
from atcr_mj.run import loop_on
from atcr_mj.trace import Trace
from atcr_mj.world.scene import build_scene


def test_one_mjdata_is_read_without_a_copy_and_many_are_stacked():
    scenes = [build_scene(), build_scene()]
    base = scenes[0].info.base_body_id
    one, two = DataStepper(scenes[:1], base), DataStepper(scenes, base)
    assert one.live and not two.live
    act = np.array(scenes[0].info.wheel_actuator_ids)
    for st in (one, two):
        ids = np.arange(len(st.datas))
        st.set_ctrl(ids, act, np.full((len(ids), act.size), 0.5))
        st.step(ids, nstep=5)
    r1, r2 = one.read(), two.read()
    d = one.datas[0]
    assert np.shares_memory(r1["qpos"], d.qpos) and np.shares_memory(r1["act"], d.act)
    assert r1["time"][0] == d.time > 0
    for name, field in (("qpos", "qpos"), ("qvel", "qvel"), ("sensordata", "sensordata"),
                        ("act", "act"), ("xpos", "xpos"), ("base_xmat", "xmat")):
        assert not np.shares_memory(r2[name], getattr(two.datas[0], field))  # stacked copies
        np.testing.assert_array_equal(r2[name][0], r2[name][1])  # the same scene, same ctrl
        np.testing.assert_array_equal(r1[name][0], r2[name][0])
    one.step(np.arange(1), nstep=5)
    assert one.read()["qpos"] is r1["qpos"] and one.read()["time"][0] == d.time  # refreshed


def test_a_live_write_of_act_is_the_state_at_the_next_step():
    scenes = [build_scene()]
    base = scenes[0].info.base_body_id
    st, other = DataStepper(scenes, base), BatchStepper([build_scene()], base, nthread=1)
    cols = np.array([0, 1])
    for s in (st, other):
        s.read()["act"][:, cols] = 0.25  # the integrators, written through read()'s arrays
        s.step(np.arange(1), nstep=1)
    assert st.datas[0].act[cols].tolist() != [0.0, 0.0]
    np.testing.assert_array_equal(st.read()["act"], other.read()["act"])
    np.testing.assert_array_equal(st.read()["qvel"], other.read()["qvel"])


def _cfgs():
    out = []
    for mu in (0.4, 0.9):
        cfg = scenarios.get("tow_circle")
        cfg.duration, cfg.trolleys, cfg.floor.mu = 1.0, 1, mu
        out.append(cfg)
    return out


@pytest.mark.slow
def test_one_mjdata_many_mjdata_and_the_batch_give_the_same_traces():
    cfgs = _cfgs()
    single = [loop_on([c], PhysicsPlant([SimParams.of(c)], stepper="data")) for c in cfgs]
    many = loop_on(cfgs, PhysicsPlant([SimParams.of(c) for c in cfgs], stepper="data"))
    batch = loop_on(cfgs, PhysicsPlant([SimParams.of(c) for c in cfgs], stepper="batch",
                                       nthread=2))
    assert sorted(many.data) == sorted(batch.data) == sorted(single[0].data)
    for name in many.data:
        np.testing.assert_array_equal(many[name], batch[name], err_msg=name)
        for i, one in enumerate(single):
            np.testing.assert_array_equal(many[name][:, i], one[name][:, 0], err_msg=name)
    # the runs differ (the floors do), so equal traces are not equal by accident
    assert not np.array_equal(many["q"][:, 0], many["q"][:, 1])


def test_fill_records_what_put_would_have_broadcast_row_by_row():
    K, n = 5, 3
    rng = np.random.default_rng(0)
    p, rho = rng.normal(size=(K + 2, 2)), rng.normal(size=(K + 2, 3))
    by_tick, at_once = Trace.allocate(K + 2, n), Trace.allocate(K + 2, n)
    for k in range(K):
        by_tick.put(k, 0.1 * k, {}, p_ref=p[k : k + 1], rho=rho[k])
    at_once.fill(K, p_ref=p, rho=rho)
    for name in ("p_ref", "rho"):
        assert at_once[name].shape == by_tick[name].shape
        np.testing.assert_array_equal(at_once[name], by_tick[name])  # NaN after K in both
    assert np.isnan(at_once["rho"][K:]).all()


def test_the_trace_error_at_once_is_the_error_of_each_tick():
    rng = np.random.default_rng(1)
    K, n = 40, 2
    q = rng.normal(scale=4.0, size=(K, n, 3))
    p = rng.normal(size=(K, n, 2))
    phi = rng.normal(scale=4.0, size=(K, n))
    q[3, 1, 2], phi[3, 1] = -0.0, 0.0  # a signed zero's wrap
    whole = pose_error(q, p, phi)
    for k in range(K):
        tick = true_error(q[k], RefSample(p[k], p[k], p[k]), phi[k])
        assert whole[k].tobytes() == tick.tobytes()
    assert np.all((whole[..., 2] >= -np.pi) & (whole[..., 2] < np.pi))
