"""``atcr-mj identify`` (issue 28): the log layout, each fit against known values, the
"not identifiable" answers and their messages, the twin it writes, and (slow) recovery of a
hidden truth from logs of the harness's own MuJoCo robot, a truth the plant cannot represent
(a motor dead band), and the replay on held-out segments.

The fast tests build their logs from a kinematic unicycle in numpy (:func:`unicycle_log`):
every number is known exactly, and no MuJoCo runs.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy.signal import cont2discrete

from atcr_mj.cli import main
from atcr_mj.control.mapper import WheelMapper, chi_of_mu
from atcr_mj.errors import ConfigError
from atcr_mj.identify import twin
from atcr_mj.identify.chi import fit_chi
from atcr_mj.identify.drive import discrete, response, setpoints
from atcr_mj.identify.estimate import ar1_inflation, mean_interval
from atcr_mj.identify.log import check_columns, read_log, write_log
from atcr_mj.identify.sensing import fit_gyro, fit_localisation
from atcr_mj.world.assets import check_calibration

R, B, H = 0.08, 0.38, 0.01


def unicycle_log(seed: int = 0, chi: float = 2.5, latency: float = 0.08,
                 sigma_xy: float = 0.02, sigma_th: float = 0.01, bias: float = 0.002,
                 noise_density: float = 3e-4, turning: bool = True, seconds: float = 60.0,
                 accelerate: bool = True) -> dict[str, np.ndarray]:
    """A log of a kinematic skid-steer: the wheels follow the commands exactly (ideal track),
    the body turns at ``r (ω_r − ω_l)/(χ b)``; gyro, odometry and delayed fixes as the
    generator's sensors. 2 s standing still first."""
    rng = np.random.default_rng(seed)
    n = int(seconds / H)
    u = np.zeros((n, 2))
    k = 200
    while k < n:
        hold = int(rng.uniform(1.0, 2.0) / H)
        v = rng.uniform(0.2, 0.8) if accelerate else 0.5
        w = rng.choice([-1, 1]) * rng.uniform(0.3, 1.0) if turning and rng.random() < 0.6 \
            else 0.0
        u[k:k + hold] = (v, w)
        k += hold
    if not accelerate:
        u[200:, 0] = 0.5
    wl = (u[:, 0] - u[:, 1] * B / 2) / R
    wr = (u[:, 0] + u[:, 1] * B / 2) / R
    wz = R * (wr - wl) / (chi * B)
    v = R * (wl + wr) / 2
    th = np.cumsum(wz) * H
    x, y = np.cumsum(v * np.cos(th)) * H, np.cumsum(v * np.sin(th)) * H
    gyro = wz + bias + noise_density / math.sqrt(H) * rng.standard_normal(n)
    oth = np.cumsum(gyro) * H
    ox, oy = np.cumsum(v * np.cos(oth)) * H, np.cumsum(v * np.sin(oth)) * H
    fix = np.full((n, 3), np.nan)
    lag = int(round(latency / H))
    for j in range(lag, n, 10):
        fix[j] = (x[j - lag], y[j - lag], th[j - lag]) + rng.standard_normal(3) * (
            sigma_xy, sigma_xy, sigma_th)
    return {"t": H * np.arange(n), "segment": np.zeros(n), "floor": np.full(n, "dry"),
            "mu": np.full(n, 0.8), "trolleys": np.zeros(n), "cmd_v": u[:, 0],
            "cmd_w": u[:, 1], "wheel_l": wl, "wheel_r": wr, "odom_x": ox, "odom_y": oy,
            "odom_th": oth, "gyro_z": gyro, "fix_x": fix[:, 0], "fix_y": fix[:, 1],
            "fix_th": fix[:, 2]}


# ------------------------------------------------------------------------------ the log
def test_csv_and_npz_round_trip_every_column(tmp_path: Path):
    cols = unicycle_log(seconds=5.0)
    for name in ("log.csv", "log.npz"):
        log = read_log(write_log(tmp_path / name, cols))
        assert log.dt == pytest.approx(H)
        assert log.segments() == [0] and log.group(0) == ("dry", 0)
        for c in ("t", "cmd_v", "gyro_z", "fix_x"):
            np.testing.assert_allclose(log[c], cols[c], rtol=0, atol=1e-12, equal_nan=True)
        assert not log.has("torque_l") and not log.has("hitch")


@pytest.mark.parametrize(("change", "message"), [
    (lambda c: c.pop("gyro_z"), "column 'gyro_z' is missing"),
    (lambda c: c.__setitem__("wheel_x", c["wheel_l"]), "column 'wheel_x' is not a log column"),
    (lambda c: c.__setitem__("t", c["t"][::-1].copy()), "column 't' must increase strictly"),
    (lambda c: c["fix_y"].__setitem__(np.flatnonzero(np.isfinite(c["fix_x"]))[0], np.nan),
     "column 'fix_y' must be NaN exactly where fix_x is"),
    (lambda c: c["trolleys"].__setitem__(7, 2.0), "column 'trolleys' changes inside segment"),
    (lambda c: c["cmd_v"].__setitem__(3, np.inf), "column 'cmd_v' must be finite"),
])
def test_a_bad_log_names_the_column(change, message):
    cols = unicycle_log(seconds=5.0)
    change(cols)
    with pytest.raises(ConfigError, match=message):
        check_columns(cols)


def test_cli_bad_log_is_one_line_exit_2_nothing_written(tmp_path: Path, capsys):
    cols = unicycle_log(seconds=5.0)
    cols.pop("cmd_w")
    np.savez(tmp_path / "bad.npz", **cols)
    out = tmp_path / "out"
    assert main(["identify", str(tmp_path / "bad.npz"), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "LOG: column 'cmd_w' is missing; required:" in err
    assert not out.exists()
    assert main(["identify", str(tmp_path / "nope.csv"), "--out", str(out)]) == 2
    assert "is not a file" in capsys.readouterr().err and not out.exists()


# ------------------------------------------------------------------------ the drive model
@pytest.mark.parametrize(("wn", "zeta"), [(62.8, 1.0), (30.0, 0.5), (50.0, 2.0)])
def test_closed_form_zoh_equals_scipy(wn: float, zeta: float):
    num, den, _ = cont2discrete(([wn**2], [1.0, 2 * zeta * wn, wn**2]), H, method="zoh")
    b, a = discrete(wn, zeta, H)
    np.testing.assert_allclose(b, np.ravel(num)[1:], rtol=1e-9)
    np.testing.assert_allclose(a, np.ravel(den), rtol=1e-9)


def test_step_response_is_the_critically_damped_curve():
    """``ω(t) = 1 − (1 + ω_n t) e^{−ω_n t}`` at the end of each tick of a unit step."""
    wn = 40.0
    y = response(np.ones(50), wn, 1.0, H)
    t = H * np.arange(1, 51)
    np.testing.assert_allclose(y, 1 - (1 + wn * t) * np.exp(-wn * t), atol=1e-12)
    np.testing.assert_allclose(response(np.ones(50), wn, 1.0, H, dead=2)[2:], y[:-2])


def test_batched_setpoints_equal_the_mapper_at_each_limit():
    rng = np.random.default_rng(3)
    cmd = np.repeat(rng.uniform([-0.5, -1.0], [0.9, 1.0], (20, 2)), 15, axis=0)
    accels = np.array([5.0, 40.0, 300.0])
    got = setpoints(cmd, R, B, math.inf, accels, H)
    for j, a in enumerate(accels):
        m = WheelMapper(R, B, 1.0, math.inf, a, H, (0, 1))
        m.reset(1)
        want = np.array([m(cmd[k:k + 1])[0][0] for k in range(len(cmd))])
        np.testing.assert_allclose(got[j], want, rtol=1e-12, atol=1e-12)


# ------------------------------------------------------------------------------ intervals
def test_ar1_inflation_of_white_and_correlated_noise():
    rng = np.random.default_rng(0)
    assert ar1_inflation(rng.standard_normal(20000)) == pytest.approx(1.0, abs=0.15)
    e = rng.standard_normal(200000)
    x = np.empty_like(e)
    x[0] = e[0]
    for i in range(1, len(e)):
        x[i] = 0.9 * x[i - 1] + e[i]
    assert ar1_inflation(x) == pytest.approx(19.0, rel=0.15)  # (1 + 0.9)/(1 - 0.9)


def test_mean_interval_covers_about_95_percent():
    rng = np.random.default_rng(1)
    inside = 0
    for _ in range(400):
        _, lo, hi = mean_interval(rng.normal(2.0, 1.0, 200))
        inside += lo <= 2.0 <= hi
    assert 0.91 <= inside / 400 <= 0.99


# ------------------------------------------------------------------------------ chi, sensing
def test_chi_recovered_within_its_interval():
    log = check_columns(unicycle_log(chi=2.5, noise_density=2e-3))
    e = fit_chi(log, [0], R, B)[("dry", 0)]
    assert e.identified and e.lo <= 2.5 <= e.hi and e.hi - e.lo < 0.1


def test_chi_without_turning_is_not_identifiable_and_says_what_to_drive():
    log = check_columns(unicycle_log(turning=False))
    e = fit_chi(log, [0], R, B)[("dry", 0)]
    assert not e.identified and e.value is None
    assert "no steady turning on floor 'dry' with 0 trolleys" in e.reason
    assert "drive >= 3 s of steady turns" in e.remedy
    assert e.text().startswith("not identifiable from this log: no steady turning")


def test_gyro_bias_and_noise_recovered():
    log = check_columns(unicycle_log(bias=0.003, noise_density=5e-4, seconds=20.0))
    bias, noise = fit_gyro(log, [0])
    assert bias.lo <= 0.003 <= bias.hi and noise.lo <= 5e-4 <= noise.hi
    moving = unicycle_log()
    moving["cmd_v"][:] = 0.3  # never still
    bias, _ = fit_gyro(check_columns(moving), [0])
    assert not bias.identified and "never stood still" in bias.reason


def test_gyro_noise_density_is_not_inflated_by_the_body_rocking_at_standstill():
    """A standing robot still rocks on its tyres (the harness's: a 0.4-0.5 mrad/s std, as much
    as 23 % of a quiet gyro's variance): a slow 4 Hz wobble under the white noise must not
    read as noise density (the plain standstill std read it 11 % high, outside its
    interval); the differences of consecutive samples cancel it."""
    cols = unicycle_log(seed=2, seconds=40.0)
    n = len(cols["t"])
    for c in ("cmd_v", "cmd_w", "wheel_l", "wheel_r"):
        cols[c] = np.zeros(n)
    rng = np.random.default_rng(11)
    density = 1e-4  # rad/s/sqrt(Hz): 1 mrad/s per sample at 100 Hz
    rock = 7e-4 * np.sin(2 * math.pi * 4.0 * cols["t"])
    cols["gyro_z"] = 0.002 + rock + density / math.sqrt(H) * rng.standard_normal(n)
    bias, noise = fit_gyro(check_columns(cols), [0])
    assert noise.covers(density) and abs(noise.value / density - 1) < 0.03, noise.text()
    assert bias.covers(0.002)
    # the interval is that of 2N/3 degrees of freedom, not N: about 95 % over white noise
    hits = 0
    for seed in range(200):
        g = density / math.sqrt(H) * np.random.default_rng(seed).standard_normal(n)
        cols["gyro_z"] = g
        hits += fit_gyro(check_columns(cols), [0])[1].covers(density)
    assert 180 <= hits <= 198, hits


def test_latency_and_sigma_recovered_against_odometry():
    log = check_columns(unicycle_log(latency=0.08, sigma_xy=0.02, sigma_th=0.01,
                                     seconds=120.0))
    lat, sxy, sth, cost = fit_localisation(log, [0])
    assert lat.lo <= 0.08 <= lat.hi and lat.hi - lat.lo < 0.06
    assert sxy.lo <= 0.02 <= sxy.hi and sth.lo <= 0.01 <= sth.hi
    assert np.argmin(cost) * H / 4 == pytest.approx(0.08, abs=0.02)


def test_latency_without_turns_is_not_identifiable():
    log = check_columns(unicycle_log(turning=False, accelerate=False, seconds=60.0))
    lat, sxy, _, _ = fit_localisation(log, [0])
    assert not lat.identified and "the turn rate barely changed between fixes" in lat.reason
    assert "start and stop turns" in lat.remedy
    assert sxy.identified  # sigma still is: it needs no motion


# ------------------------------------------------------------------------------ the twin
def test_calibration_is_one_the_mapper_reads():
    from atcr_mj.identify.estimate import Estimate

    chis = {("dry", 0): Estimate("c", "", 3.0, 2.9, 3.1), ("wet", 0): Estimate("c", "", 2.0,
            1.9, 2.1), ("mid", 0): Estimate("c", "", 2.6, 2.5, 2.7),
            ("dry", 3): Estimate("c", "", 3.4, 3.3, 3.5)}
    mus = {("dry", 0): 0.8, ("wet", 0): 0.3, ("mid", 0): 0.5, ("dry", 3): 0.8}
    cal = twin.calibration(chis, mus, "log.csv")
    check_calibration(cal, "calibration.json")
    for mu, chi in ((0.8, 3.0), (0.3, 2.0), (0.5, 2.6)):
        assert float(chi_of_mu(mu, cal, 0)) == pytest.approx(chi)
    assert float(chi_of_mu(0.8, cal, 3)) == pytest.approx(3.4)  # one floor: a constant
    assert twin.calibration({("x", 0): Estimate("c", "")}, {("x", 0): 0.5}, "l") is None


# ------------------------------------------------------------------------------ MuJoCo (slow)
@pytest.fixture(scope="module")
def generated(tmp_path_factory):
    """A log of the harness's ATCR with a hidden truth and its identification (replay on)."""
    from atcr_mj.identify.api import identify
    from atcr_mj.identify.generate import Segment, Truth, generate

    folder = tmp_path_factory.mktemp("ident")
    truth = Truth(segments=(Segment("dry", 0.8, 0, 25.0), Segment("wet", 0.3, 0, 20.0),
                            Segment("dry", 0.8, 3, 25.0), Segment("dry", 0.8, 0, 15.0)),
                  bandwidth_hz=15.0, wheel_accel_max=30.0, fix_latency=0.1, seed=5)
    cols, facts = generate(truth)
    path = write_log(folder / "log.csv", cols)
    return truth, facts, identify(path, folder / "out", replay=True, verbose=False), folder


@pytest.mark.slow
def test_hidden_truth_recovered_within_the_intervals(generated):
    from atcr_mj.identify.generate import _robot

    truth, facts, res, _ = generated
    est = res["estimates"]
    robot = _robot(truth)
    want = {"speed_kp": robot.speed_kp, "speed_ki": robot.speed_ki,
            "wheel_accel_max": truth.wheel_accel_max, "fix_latency": truth.fix_latency,
            "fix_sigma_xy": truth.fix_sigma_xy, "gyro_noise_density": truth.gyro_noise_density,
            "gyro_bias": truth.gyro_bias, "trolley_crr_m": facts["crr_m"] * 1.0}
    missed = {k: (v, est[k]["lo"], est[k]["hi"]) for k, v in want.items()
              if not (est[k]["value"] is not None and est[k]["lo"] <= v <= est[k]["hi"])}
    assert len(missed) <= 1, missed  # 95 % intervals: one miss in eight is chance
    for seg, chi in zip(truth.segments[:3], facts["segment_chi"][:3], strict=True):
        e = res["chi"][f"{seg.floor}/{seg.trolleys}"]
        assert e["lo"] <= chi <= e["hi"], (seg, chi, e)
    lim = est["wheel_torque_limit"]
    assert lim["value"] is None and "the torques never reached a limit" in lim["reason"]


@pytest.mark.slow
def test_the_twin_runs_and_replays_the_held_out_segment(generated):
    from atcr_mj.config import apply_override
    from atcr_mj.config.schema import ScenarioConfig
    from atcr_mj.identify.generate import _robot
    from atcr_mj.identify.replay import replay_segment
    from atcr_mj.world.robot_spec import read_robot_spec
    from atcr_mj.world.trolleys import TrolleyConfig

    _, _, res, folder = generated
    out = folder / "out"
    assert res["held_out_segments"] == [3] and 3 not in res["fitted_segments"]
    spec = read_robot_spec(str(out / "robot.toml"))
    assert spec.load_calibration()["by_trolleys"].keys() == {"0", "3"}
    cfg = ScenarioConfig()
    apply_override(cfg, "robot.spec", str(out / "robot.toml"))
    for line in (out / "set.txt").read_text().splitlines():
        key, value = line.removeprefix("--set ").split("=")
        apply_override(cfg, key, value)
    cfg.robot.check()
    (r,) = res["replay"]
    truth, _, _, _ = generated
    own = replay_segment(read_log(folder / "log.csv"), 3, _robot(truth), TrolleyConfig(),
                         truth.wheel_accel_max, truth.fix_latency)
    assert r["path_m"] > 3.0  # m, driven open loop
    # the twin's mean error (its perturbed runs) against the truth's own run-to-run spread:
    # 3x for one seed here (8 draws of a chaotic replay); tools/identify_recovery.py measures
    # the 2x over 20 seeds
    assert 0.01 < r["spread_xy"] <= 3 * own.spread_xy
    assert r["rms_xy"] <= 3 * own.spread_xy
    report = (out / "report.md").read_text()
    assert "Replay on held-out segments" in report and "not identifiable from this log" in report


@pytest.mark.slow
def test_torque_limit_identified_when_the_drive_saturates(tmp_path: Path):
    from atcr_mj.identify.drive import fit_torque_limit
    from atcr_mj.identify.generate import Segment, Truth, generate

    truth = Truth(segments=(Segment("dry", 0.8, 0, 15.0),), wheel_torque_limit=3.0,
                  wheel_accel_max=200.0, seed=2)
    log = check_columns(generate(truth)[0])
    e = fit_torque_limit(log, [0], 2)
    assert e.identified and e.lo <= 3.0 <= e.hi


@pytest.mark.slow
def test_a_dead_band_the_plant_cannot_represent_shows_as_residuals_and_width():
    """The same truth with and without a 1 rad/s motor dead band: the drive fit of the dead
    band's log has a larger residual and a wider ω_n interval (no false confidence)."""
    from atcr_mj.identify.drive import fit_drive
    from atcr_mj.identify.generate import Segment, Truth, generate

    fits = []
    for band in (0.0, 1.0):
        truth = Truth(segments=(Segment("dry", 0.8, 0, 25.0),), dead_band=band, seed=4)
        log = check_columns(generate(truth)[0])
        fits.append(fit_drive(log, [0], R, B, 19.635, 2))
    clean, band = fits
    rms = [float(np.sqrt(np.mean(f.residuals**2))) for f in fits]
    assert rms[1] > 3 * rms[0], rms
    width = [(f.omega_n.hi - f.omega_n.lo) / f.omega_n.value if f.omega_n.identified
             else math.inf for f in fits]  # not identifiable: the widest answer
    assert width[1] > 1.5 * width[0], width


def test_replay_needs_a_held_out_segment(tmp_path: Path, capsys):
    path = write_log(tmp_path / "one.npz", unicycle_log(seconds=5.0))
    assert main(["identify", str(path), "--out", str(tmp_path / "o"), "--replay"]) == 2
    err = capsys.readouterr().err
    assert "--replay: needs a (floor, trolleys) group with >= 2 segments" in err
    assert not (tmp_path / "o").exists()


# ------------------------------------------------------------------------------ rosbag2
def write_bag(path: Path, cols: dict[str, np.ndarray]) -> None:
    """The log ``cols`` as a ROS 2 bag, with rosbags' own writer: every sample a joint state,
    command, odometry and IMU message, each fix a pose, each segment start a marker."""
    rosbags = pytest.importorskip("rosbags")  # the identify extra
    del rosbags
    from rosbags.rosbag2 import Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_HUMBLE)
    T = ts.types  # noqa: N806

    def header(t: float):  # noqa: ANN202
        sec = int(t)
        return T["std_msgs/msg/Header"](T["builtin_interfaces/msg/Time"](
            sec, int(round((t - sec) * 1e9))), "map")

    def vec(x: float = 0.0, y: float = 0.0, z: float = 0.0):  # noqa: ANN202
        return T["geometry_msgs/msg/Vector3"](x, y, z)

    def pose(x: float, y: float, th: float):  # noqa: ANN202
        return T["geometry_msgs/msg/Pose"](T["geometry_msgs/msg/Point"](x, y, 0.0),
                                           T["geometry_msgs/msg/Quaternion"](
                                               0.0, 0.0, math.sin(th / 2), math.cos(th / 2)))

    cov36 = np.zeros(36)
    cov9 = np.zeros(9)
    types = {"/cmd_vel": "geometry_msgs/msg/Twist", "/odom": "nav_msgs/msg/Odometry",
             "/joint_states": "sensor_msgs/msg/JointState", "/imu": "sensor_msgs/msg/Imu",
             "/localization_pose": "geometry_msgs/msg/PoseWithCovarianceStamped",
             "/atcr/segment": "std_msgs/msg/String"}
    with Writer(path, version=8) as w:
        conn = {k: w.add_connection(k, v, typestore=ts) for k, v in types.items()}

        def put(topic: str, t: float, msg) -> None:  # noqa: ANN001
            w.write(conn[topic], int(round(t * 1e9)), ts.serialize_cdr(msg, types[topic]))

        seg_prev = None
        for i, t in enumerate(cols["t"]):
            if cols["segment"][i] != seg_prev:
                seg_prev = cols["segment"][i]
                put("/atcr/segment", t, T["std_msgs/msg/String"](
                    f"floor={cols['floor'][i]} mu={cols['mu'][i]:g} "
                    f"trolleys={int(cols['trolleys'][i])}"))
            put("/cmd_vel", t, T["geometry_msgs/msg/Twist"](vec(cols["cmd_v"][i]),
                                                           vec(z=cols["cmd_w"][i])))
            wl, wr = cols["wheel_l"][i], cols["wheel_r"][i]
            put("/joint_states", t, T["sensor_msgs/msg/JointState"](
                header(t), ["front_left", "front_right", "rear_left", "rear_right"],
                np.zeros(4), np.array([wl, wr, wl, wr]), np.zeros(0)))
            put("/odom", t, T["nav_msgs/msg/Odometry"](
                header(t), "base", T["geometry_msgs/msg/PoseWithCovariance"](
                    pose(cols["odom_x"][i], cols["odom_y"][i], cols["odom_th"][i]), cov36),
                T["geometry_msgs/msg/TwistWithCovariance"](
                    T["geometry_msgs/msg/Twist"](vec(), vec()), cov36)))
            q = T["geometry_msgs/msg/Quaternion"](0.0, 0.0, 0.0, 1.0)
            put("/imu", t, T["sensor_msgs/msg/Imu"](header(t), q, cov9,
                                                    vec(z=cols["gyro_z"][i]), cov9, vec(), cov9))
            if np.isfinite(cols["fix_x"][i]):
                put("/localization_pose", t, T["geometry_msgs/msg/PoseWithCovarianceStamped"](
                    header(t), T["geometry_msgs/msg/PoseWithCovariance"](
                        pose(cols["fix_x"][i], cols["fix_y"][i], cols["fix_th"][i]), cov36)))


def test_rosbag2_round_trip(tmp_path: Path):
    """A log written as a bag with rosbags' writer reads back as the same log: the columns
    at the same samples (the yaw through a quaternion), the segments from the markers."""
    a, b = unicycle_log(seed=1, seconds=4.0), unicycle_log(seed=2, seconds=3.0, chi=2.0)
    b["t"] = b["t"] + a["t"][-1] + H
    b["segment"][:], b["floor"][:], b["mu"][:], b["trolleys"][:] = 1, "wet", 0.3, 2
    cols = {k: np.concatenate([a[k], b[k]]) for k in a}
    write_bag(tmp_path / "bag", cols)
    log = read_log(tmp_path / "bag")
    assert log.dt == pytest.approx(H) and log.segments() == [0, 1]
    assert log.group(0) == ("dry", 0) and log.group(1) == ("wet", 2) and log.mu_of(1) == 0.3
    n = log.n
    assert n == len(cols["t"]) - 1  # up to the last joint state, at 100 Hz
    for c in ("cmd_v", "cmd_w", "wheel_l", "wheel_r", "odom_x", "odom_y", "gyro_z", "fix_x",
              "fix_th"):
        np.testing.assert_allclose(log[c], cols[c][:n], atol=1e-9, equal_nan=True, err_msg=c)
    np.testing.assert_allclose(np.diff(log["odom_th"]), np.diff(cols["odom_th"][:n]),
                               atol=1e-9)
    assert not log.has("torque_l")  # the joint states carry no effort
    with pytest.raises(ConfigError, match="--topic: imu: topic '/gyro' is not in the bag"):
        read_log(tmp_path / "bag", {"topics": {"imu": "/gyro"}})


@pytest.mark.slow
def test_cli_writes_the_twin_and_owns_its_folder(tmp_path: Path, capsys):
    """``atcr-mj identify LOG --out DIR`` on a unicycle log: exit 0, the twin's files and the
    manifest; a user's non-empty folder is refused (exit 2) and left as it was."""
    path = write_log(tmp_path / "log.npz", unicycle_log(seconds=30.0))
    out = tmp_path / "out"
    assert main(["identify", str(path), "--out", str(out), "-q"]) == 0
    names = {p.name for p in out.iterdir()}
    assert {"report.md", "residuals.png", "identified.json", "robot.toml", "set.txt",
            "calibration.json", ".atcr-mj.json"} <= names
    text = capsys.readouterr().out
    assert "chi[dry, 0 trolleys]: " in text and "trolley_crr_m: not identifiable" in text
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("mine")
    assert main(["identify", str(path), "--out", str(mine)]) == 2
    assert [p.name for p in mine.iterdir()] == ["notes.txt"]


def test_trolley_drag_from_torques_against_driving_alone():
    """No hitch column: the chain's drag is the drive force towing minus alone; a known
    0.4 kg per trolley (2 trolleys, 7.85 N) over a 5 N robot resistance is recovered."""
    from atcr_mj.identify.drag import G, fit_drag

    rng = np.random.default_rng(7)
    a, b = unicycle_log(seed=3, turning=False, seconds=30.0), \
        unicycle_log(seed=4, turning=False, seconds=30.0)
    b["t"] = b["t"] + a["t"][-1] + H
    b["segment"][:], b["trolleys"][:] = 1, 2
    cols = {k: np.concatenate([a[k], b[k]]) for k in a}
    force = np.sign(cols["cmd_v"]) * (5.0 + 0.4 * G * cols["trolleys"])  # N, steady
    tau = force * R / 2 + 0.02 * rng.standard_normal(len(force))
    cols["torque_l"], cols["torque_r"] = tau, tau.copy()
    e = fit_drag(check_columns(cols), [0, 1], R)
    assert e.identified and e.lo <= 0.4 <= e.hi and e.hi - e.lo < 0.02
    assert "(drive force towing - alone)" in e.method
    alone = fit_drag(check_columns({k: v for k, v in a.items()}), [0], R)
    assert not alone.identified and alone.reason == "no segment tows trolleys"


def test_trolley_crr_m_is_the_models_through_the_twins_chain():
    """The harness's chain drags more than ``n Crr m g`` on a log's steady rows (a low-Crr
    chain still settles 1.5 s after a speed change): with a quiet load cell the physical
    ``F/(n g)`` misses the Crr*m that made the log; calibrated through the twin's own chain it
    covers it (what the twin's ``trolley.rolling_resistance`` must be)."""
    from atcr_mj.identify.drag import calibrate_drag, fit_drag
    from atcr_mj.identify.generate import Segment, Truth, _robot, generate

    truth = Truth(segments=(Segment("dry", 0.7, 3, 30.0),), rolling_resistance=0.01,
                  hitch_noise=0.05, seed=101)
    log = check_columns(generate(truth)[0])
    crr_m = truth.rolling_resistance * truth.trolley_mass
    raw = fit_drag(log, [0], 0.095)
    assert raw.value > 1.01 * crr_m and not raw.covers(crr_m)  # the physical drag, 2.5 % more
    e = calibrate_drag(raw, log, [0], 0.095, _robot(truth), truth.wheel_accel_max)
    assert e.name == "trolley_crr_m" and e.covers(crr_m) and abs(e.value / crr_m - 1) < 0.005
    assert "calibrated through the twin's chain" in e.method and e.hi - e.lo < 0.02


def _noisy_map(x: np.ndarray, delta: float, sigma: float) -> np.ndarray:
    """A twin's apparent response ``y(ln Kp, ln Ki, ln a)`` like the harness's (ζω peaks in
    Kp, ω² falls with Kp and rises with Ki) plus its chaotic noise: a draw fixed by
    ``(x, δ)``, as the MuJoCo twin's is."""
    d = x - np.log([13.0, 450.0, 40.0])
    y = np.array([0.35 * d[0] + 0.5 * d[1] - 1.5 * d[0] ** 2 + 0.02 * d[2],
                  -0.8 * d[0] + 1.0 * d[1] + 0.3 * d[1] ** 2, 0.05 * d[0] + 1.0 * d[2]])
    key = np.frombuffer(np.r_[x, delta].tobytes(), dtype=np.uint32)
    return y + sigma * np.array([1.0, 1.0, 0.03]) * np.random.default_rng(key).standard_normal(3)


def test_gain_matching_covers_the_truth_through_a_noisy_nonlinear_twin(monkeypatch):
    """Indirect inference through a twin whose response is noisy (stick-slip) and not linear
    (a second Kp gives the same response): the interval carries the log's error, the
    truth's own noise draw and the twin's, and the other branch, and covers the truth in
    >= 90 % of 30 draws (a Broyden Jacobian learnt from the iteration's own small steps
    walked 34 % away from the truth in a seed). 100 bootstrap replicates instead of 300
    keep it fast."""
    from atcr_mj.identify import gains
    from atcr_mj.identify.gains import match

    monkeypatch.setattr(gains, "BOOT", 100)
    rng = np.random.default_rng(3)
    sd_log = np.array([0.02, 0.03, 0.003])
    cov_log = np.diag(sd_log**2)
    hits, errs = np.zeros(3), []
    for trial in range(30):
        sigma = [0.002, 0.01, 0.02][trial % 3]
        x_true = np.log([13.0, 450.0, 40.0]) + rng.uniform(-0.2, 0.2, 3)
        target = (_noisy_map(x_true, 0.5, sigma) + sd_log * rng.standard_normal(3))
        x0 = x_true + rng.uniform(-0.2, 0.2, 3)  # the rigid formula's start, off by 20 %
        got = match(lambda x, d, s=sigma: _noisy_map(x, d, s), x0, target, cov_log)
        assert got is not None
        hits += (got["lo"] <= x_true) & (x_true <= got["hi"])
        errs.append(np.abs(got["x"] - x_true))
    assert np.all(hits >= 27), hits
    assert np.median(np.array(errs), axis=0)[0] < 0.1  # Kp within 10 % typically
