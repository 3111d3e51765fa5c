"""The docking arm (models/docking_arm.xml, atcr_mj.world.docking_arm) and its mink IK
(atcr_mj.collect.ik): convergence on reachable targets, bounded failure with a reason on
unreachable ones, the velocity / configuration / collision limits, the arm on the ATCR under
physics, and the reachable set against the IK."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from atcr_mj.collect.ik import DockIK
from atcr_mj.world.assets import asset_path
from atcr_mj.world.docking_arm import (
    ARM_ASSET,
    arm_geometry,
    arm_info,
    attach_arm,
    mounted_arm_spec,
    reachable_set,
    robot_mount,
    step_towards,
    tip_x,
)
from atcr_mj.world.floor import FloorConfig, add_floor
from atcr_mj.world.robot import RobotConfig, load_robot

DT = 0.02  # control period of the IK tests [s]
TOL = 1e-3  # m


@pytest.fixture(scope="module")
def ik() -> DockIK:
    return DockIK(DT)


def _aim(ik: DockIK, tow: tuple[float, float, float], yaw: float) -> None:
    """Arm home, trolley placed so that its tow point is at ``tow`` (base frame)."""
    pose, dz = ik.trolley_pose_for(tow, yaw)
    ik.reset(np.zeros(3))
    ik.set_trolley(pose, dz)


def _mid(ik: DockIK) -> tuple[float, float]:
    """x of the tow point straight behind at mid reach (0.25 m), z at lift 0."""
    return ik.geometry.centre[0] - 0.12 - 0.25, float(np.mean(ik.geometry.z))


def test_mount_and_trolley_heights_come_from_the_mjcfs(ik: DockIK) -> None:
    (x, y, z), base_z = robot_mount()
    assert (x, y, z, base_z) == (-0.235, 0.0, 0.12025, 0.07975)  # atcr.xml's hitch site
    assert ik.frame_z == pytest.approx(0.0747 - 0.07975, abs=1e-12)  # trolley.xml frame body
    np.testing.assert_allclose(ik.tow_offset, [0.51, 0.0, 0.1253])
    assert tip_x(0.35) == pytest.approx(-0.235 - 0.04 - 0.12 - 0.35)
    # the dock target sits at the tow point, its x axis turned back towards the arm
    _aim(ik, (-0.7, 0.05, 0.13), 0.3)
    p, yaw = ik.target()
    np.testing.assert_allclose(p, [-0.7, 0.05, 0.13], atol=1e-12)
    assert yaw == pytest.approx(0.3 - math.pi)


@pytest.mark.parametrize(("name", "dy", "yaw", "dz", "steps"), [
    ("straight behind, mid reach", 0.0, 0.0, 0.0, 70),
    ("lateral offset 0.10 m", 0.10, 0.0, 0.0, 70),
    ("trolley yaw 0.15 rad", 0.0, 0.15, 0.0, 70),
    ("lift +0.02 m", 0.0, 0.0, 0.02, 70),
])
def test_reachable_targets_converge(ik: DockIK, name: str, dy: float, yaw: float, dz: float,
                                    steps: int) -> None:
    # 0.25 m of telescope at 0.2 m/s is 1.25 s = 63 steps of 20 ms: the velocity limit, not
    # the solver, sets the count
    x, z = _mid(ik)
    _aim(ik, (x, dy, z + dz), yaw)
    r = ik.solve(tol_pos=TOL)
    assert r.reachable, r.reason
    assert r.reason is None
    assert r.pos_err < TOL
    assert r.steps <= steps
    assert np.all(r.q >= ik.lo) and np.all(r.q <= ik.hi)
    assert r.q[0] == pytest.approx(dz, abs=1e-3)
    # the hitch yaw is the bearing; the trolley's own yaw is left as the (reported) error
    bearing = -math.atan2(dy, 0.37)
    assert r.q[1] == pytest.approx(bearing, abs=2e-3)
    assert r.yaw_err == pytest.approx(bearing - yaw, abs=2e-3)


def test_unreachable_far_behind(ik: DockIK) -> None:
    x, z = _mid(ik)
    _aim(ik, (-1.5, 0.0, z), 0.0)
    r = ik.solve(tol_pos=TOL)
    assert not r.reachable
    assert r.reason is not None and "beyond reach" in r.reason
    assert "target 0.605 m beyond reach" in r.reason  # 1.5 - 0.275 - 0.62
    assert r.steps <= ik.max_steps()
    assert r.q[2] == pytest.approx(0.5, abs=1e-3)  # the telescope went to its end
    assert r.pos_err == pytest.approx(0.605, abs=2e-3)


def test_unreachable_lateral_beyond_yaw_range(ik: DockIK) -> None:
    x, z = _mid(ik)
    _aim(ik, (x, 0.40, z), 0.0)  # bearing -0.82 rad, the range is +-0.6
    r = ik.solve(tol_pos=TOL)
    assert not r.reachable
    assert r.reason is not None and "beyond the yaw range" in r.reason
    assert "beyond reach" not in r.reason
    assert r.steps <= ik.max_steps()
    assert r.q[1] == pytest.approx(-0.6, abs=1e-3)


def test_solve_is_bounded_by_max_steps(ik: DockIK) -> None:
    x, z = _mid(ik)
    _aim(ik, (-1.5, 0.0, z), 0.0)
    r = ik.solve(tol_pos=TOL, max_steps=10)
    assert not r.reachable and r.steps == 10
    assert r.reason is not None and "step budget of 10 used up" in r.reason


def test_velocity_and_configuration_limits_hold_every_step(ik: DockIK) -> None:
    # a target that saturates yaw and reach: every joint is pushed against a limit
    x, z = _mid(ik)
    _aim(ik, (-1.2, 0.9, z + 0.1), 0.0)
    for _ in range(200):
        st = ik.step()
        assert np.all(np.abs(st.dq) <= ik.vmax * DT + 1e-9)
        assert np.all(st.q >= ik.lo - 1e-9) and np.all(st.q <= ik.hi + 1e-9)
    np.testing.assert_allclose(st.q, [0.04, -0.6, 0.5], atol=2e-3)


def _side_on_trolley(ik: DockIK) -> None:
    """A trolley parked side-on (yaw +pi/2), its tow eye straight behind at x - 0.5 m from
    the yaw axis and 4 cm above the lift range: the deck's long edge lies along the boom's
    path at the boom's height, so the straight reach drives jaw and tube into it."""
    g = ik.geometry
    _aim(ik, (g.centre[0] - 0.5, 0.0, g.z[1] + 0.04), math.pi / 2)


def _worst_clearance(ik: DockIK, steps: int = 150) -> float:
    """The smallest arm-to-trolley distance over ``steps`` IK steps."""
    worst = math.inf
    for _ in range(steps):
        ik.step()
        worst = min(worst, ik.clearance()[0])
    return worst


def test_collision_avoidance_keeps_min_distance() -> None:
    ik = DockIK(DT, min_distance=0.01)
    _side_on_trolley(ik)
    assert _worst_clearance(ik) >= 0.01 - 1e-4
    r = ik.solve(tol_pos=TOL)
    assert not r.reachable
    assert r.reason is not None and "blocked by collision (arm_jaw - proxy_deck" in r.reason
    assert "above the lift range" in r.reason
    # the same case without the limit goes through the deck: the case tests the limit
    free = DockIK(DT, min_distance=0.01)
    free.limits = [lim for lim in free.limits if lim is not free.collision]
    _side_on_trolley(free)
    assert _worst_clearance(free) < -0.02


def _arm_on_atcr() -> tuple[mujoco.MjModel, mujoco.MjData]:
    loaded = load_robot(RobotConfig())
    attach_arm(loaded.spec, loaded.robot.base_body, loaded.hitch_site)
    add_floor(loaded.spec, FloorConfig())
    model = loaded.spec.compile()
    return model, mujoco.MjData(model)


def test_arm_alone_loads_and_bitmasks() -> None:
    with asset_path(ARM_ASSET) as path:
        alone = mujoco.MjModel.from_xml_path(str(path))
    assert (alone.nq, alone.nu) == (3, 3)
    model, _ = _arm_on_atcr()
    arm = arm_info(model)
    assert arm.vmax == (0.05, 1.0, 0.2)
    assert arm.ranges == ((-0.04, 0.04), (-0.6, 0.6), (0.0, 0.5))

    def touch(a: int, b: int) -> bool:
        ct, ca = model.geom_contype, model.geom_conaffinity
        return bool(ct[a] & ca[b] or ct[b] & ca[a])

    floor, wheel, chassis = (model.geom(n).id for n in ("floor", "wheel_rl_geom", "chassis"))
    for g in arm.geom_ids:
        assert not touch(g, floor) and not touch(g, wheel)
        assert touch(g, chassis)  # a trolley frame has the chassis' bitmask (4/5)
    # gravity feed-forward of the lift servo = the weight it carries (MJCF header)
    lift = model.actuator("arm_lift").id
    carried = model.body_subtreemass[model.body("arm_lift").id] * 9.81
    assert model.actuator_biasprm[lift, 0] == pytest.approx(carried, abs=0.01)


@pytest.mark.parametrize("q0", [(0.0, 0.0, 0.0), (0.03, 0.4, 0.45), (-0.04, -0.6, 0.5)])
def test_servos_hold_the_arm_under_gravity(q0: tuple[float, float, float]) -> None:
    model, data = _arm_on_atcr()
    arm = arm_info(model)
    qa, ua = np.array(arm.qpos_adrs), np.array(arm.actuator_ids)
    data.qpos[qa] = q0
    data.ctrl[ua] = q0
    for _ in range(int(round(1.0 / model.opt.timestep))):
        mujoco.mj_step(model, data)
    err = np.abs(data.qpos[qa] - q0)
    assert err[0] < 1e-3 and err[1] < 1e-3 and err[2] < 1e-3
    assert data.ncon == 4  # the wheels only: no arm-chassis contact, no arm-floor contact


def _reach_move(command, seconds: float = 2.0) -> tuple[np.ndarray, np.ndarray, float]:
    """Peak |speed|, peak |force| of the reach joint and its final value under ``command``
    (ctrl of the 3 servos as a function of the previous ctrl and the time)."""
    model, data = _arm_on_atcr()
    arm = arm_info(model)
    j, u = arm.qpos_adrs[2], arm.actuator_ids[2]
    v, f = [], []
    ctrl = np.zeros(3)
    for k in range(int(round(seconds / model.opt.timestep))):
        ctrl = command(ctrl, k * model.opt.timestep)
        data.ctrl[np.array(arm.actuator_ids)] = ctrl
        mujoco.mj_step(model, data)
        v.append(data.qvel[arm.dof_adrs[2]])
        f.append(data.actuator_force[u])
    return np.abs(v).max(), np.abs(f).max(), float(data.qpos[j])


def test_reach_step_force_clamp_and_rate_limited_command() -> None:
    target = np.array([0.0, 0.0, 0.3])
    # a raw 0.3 m step: the servo saturates at its 800 N force range, and nothing else
    # limits the speed (MJCF header: the velocity limit is the command's)
    vmax_raw, fmax_raw, end_raw = _reach_move(lambda c, t: target)
    assert fmax_raw == pytest.approx(800.0)
    assert vmax_raw > 1.0
    assert end_raw == pytest.approx(0.3, abs=1e-3)
    # the same step rate-limited at the arm's limits (as the IK commands): 0.2 m/s kept
    vlim = arm_info(_arm_on_atcr()[0]).vmax
    peak, force, end = _reach_move(lambda c, t: step_towards(c, target, 0.002, vlim))
    assert peak <= 0.2 * 1.01
    assert force < 50.0
    assert end == pytest.approx(0.3, abs=1e-3)


def test_reachable_set_outline_and_ranges() -> None:
    rs = reachable_set(n=8)
    assert rs["outline"].shape == (16, 2)
    np.testing.assert_allclose(rs["centre"], [-0.275, 0.0])
    assert rs["radius"] == (0.12, 0.62)
    assert rs["z"] == pytest.approx((0.08025, 0.16025))
    # outline vertices are on the arcs: radius 0.62 (first 8) and 0.12 (last 8)
    rho = np.hypot(*(rs["outline"] - rs["centre"]).T)
    np.testing.assert_allclose(rho, [0.62] * 8 + [0.12] * 8)
    assert rs["contains"](np.array([[-0.645, 0.0], [-1.5, 0.0], [-0.5, 0.3]])).tolist() == \
        [True, False, False]
    assert arm_geometry().contains([[-0.645, 0.0, 0.2]]).tolist() == [False]  # above the lift


def test_reachable_set_agrees_with_the_ik(ik: DockIK) -> None:
    """A polar grid of 20 tow points around the yaw axis, inside and outside the annular
    sector (0.02 m / 0.02 rad or more from its edges), each with the trolley aligned to its
    bearing (so no yaw error and the deck trails away from the arm): contains() == IK
    reachable."""
    g = ik.geometry
    z = float(np.mean(g.z))
    points = [(rho, psi) for rho in (0.10, 0.30, 0.45, 0.60, 0.66)
              for psi in (-0.75, -0.3, 0.2, 0.58)]
    agree = []
    for rho, psi in points:
        tow = (g.centre[0] - rho * math.cos(psi), -rho * math.sin(psi), z)
        _aim(ik, tow, psi)
        r = ik.solve(tol_pos=TOL)
        inside = bool(reachable_set()["contains"](np.array([tow[:2]]))[0])
        agree.append(inside == r.reachable)
        assert r.reachable or r.reason  # an unreachable one always says why
    assert all(agree), [p for p, a in zip(points, agree, strict=True) if not a]
    assert sum(reachable_set()["contains"](np.array(
        [(g.centre[0] - r_ * math.cos(p), -r_ * math.sin(p)) for r_, p in points]))) == 9


def test_mounted_arm_spec_puts_the_hitch_at_tip_x() -> None:
    model = mounted_arm_spec().compile()
    data = mujoco.MjData(model)
    arm = arm_info(model)
    data.qpos[np.array(arm.qpos_adrs)] = [0.0, 0.0, 0.35]
    mujoco.mj_kinematics(model, data)
    np.testing.assert_allclose(data.site_xpos[arm.hitch_site_id], [tip_x(0.35), 0.0, 0.12025],
                               atol=1e-12)
