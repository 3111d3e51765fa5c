"""``atcr-mj bench`` with tiny settings: it runs and writes its JSON (no timing assertions)."""

from __future__ import annotations

import json
import math

import pytest

from atcr_mj.bench import circle_trace, configs, naive_loop, run_bench
from atcr_mj.cli import main

RATIOS = ("closed_loop_over_bare", "naive_over_closed_loop", "thread_speedup",
          "single_run_overhead", "sweep_over_bare", "kinematic_realtime")
TIMINGS = ("bare_batch", "closed_loop", "naive_loop", "bare_batch_1thread",
           "single_run_harness", "single_run_bare", "sweep", "kinematic_run")


@pytest.mark.slow
def test_bench_cli_writes_ratios_timings_and_config(tmp_path, capsys):
    out = tmp_path / "bench.json"
    rc = main(["bench", "--nsim", "2", "--seconds", "0.2", "--repeats", "1", "--json", str(out),
               "--render-frames", "3", "--kinematic-seconds", "0.3"])
    assert rc == 0
    res = json.loads(out.read_text())
    for key in RATIOS:
        val = res["ratios"][key]
        assert isinstance(val, float) and math.isfinite(val) and val > 0, key
    for key in TIMINGS:
        t = res["timings"][key]
        assert len(t["loop_s"]) == 1 and len(t["setup_s"]) == 1
        assert t["median_loop_s"] > 0 and math.isfinite(t["median_loop_s"])
    cfg = res["config"]
    assert cfg["nsim"] == 2 and cfg["seconds"] == 0.2 and cfg["repeats"] == 1
    assert cfg["mujoco"] and cfg["cpu_count"] >= 1 and cfg["substeps"] == 5
    assert cfg["ticks"] == 20 and cfg["physics_steps"] == 2 * 20 * 5
    assert "available" in res["render"]
    assert cfg["kinematic_seconds"] == 0.3 and cfg["kinematic_scenario"] == "paper_circle"
    # the kinematic ratio is simulated seconds over the run's loop seconds, per repetition
    k = res["timings"]["kinematic_run"]
    assert res["ratios"]["kinematic_realtime"] == pytest.approx(0.3 / k["median_loop_s"])
    assert res["cpu_ratios"]["kinematic_realtime"] == pytest.approx(
        0.3 / k["median_loop_cpu_s"])
    # the sweep is compared with the bare batch's compile + stepping (the sweep compiles too)
    b = res["timings"]["bare_batch"]
    assert b["median_total_s"] == pytest.approx(b["median_loop_s"] + b["median_setup_s"])
    assert res["ratios"]["sweep_over_bare"] == pytest.approx(
        res["timings"]["sweep"]["median_loop_s"] / b["median_total_s"])
    assert res["timings"]["sweep"]["diverged"] == 0
    text = capsys.readouterr().out
    assert "closed_loop_over_bare" in text and "sweep_over_bare" in text
    assert "kinematic_realtime" in text and "target >= 30.0" in text
    if res["nmpc"]["available"]:  # 20 Hz over 0.2 s: the solves at 0, 0.05, ..., 0.2 s
        assert res["nmpc"]["solves"] == 5 and "nmpc (one run, solves sequential): 5 " in text


def test_bench_sweep_path_runs_the_sweep_rows_and_leaves_no_folder(tmp_path, monkeypatch):
    import tempfile

    from atcr_mj.bench.sweeps import kinematic_run, sweep_path, sweep_rows

    spec, rows = sweep_rows(3, 0.1)
    assert [r.cfg.floor.mu for r in rows] == pytest.approx([0.3, 0.6, 0.9])
    assert all(r.cfg.engine == "batch" and r.cfg.duration == 0.1 for r in rows)
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    res = sweep_path(2, 0.1, 1)
    assert res["loop"] > 0 and res["diverged"] == 0
    assert list(tmp_path.iterdir()) == []  # the temporary sweep folder is removed
    k = kinematic_run(0.2)
    assert k["simulated_s"] == 0.2 and k["diverged"] == 0 and k["loop"] > 0


def test_bench_rejects_a_bad_kinematic_duration(capsys):
    assert main(["bench", "--kinematic-seconds", "0"]) == 2  # argparse: before anything runs
    assert "--kinematic-seconds: must be a number in (0, 3600]" in capsys.readouterr().err
    with pytest.raises(ValueError, match="kinematic_seconds"):
        run_bench(nsim=1, seconds=0.1, kinematic_seconds=-1.0)


@pytest.mark.slow
def test_bench_api_without_render():
    res = run_bench(nsim=2, seconds=0.1, repeats=1, render=False, closed_loop_threads=False)
    assert set(RATIOS) <= set(res["ratios"]) and res["render"]["available"] is False
    assert res["timings"]["closed_loop"]["diverged"] == 0
    from atcr_mj.bench.args import format_report

    text = format_report(res)  # issue 25: --no-render said the renderer was "unavailable"
    assert "  render: skipped (--no-render)" in text and "unavailable" not in text


def test_stage_profile_splits_the_tick_and_adds_up():
    from atcr_mj.bench.stages import STAGES, stage_profile
    from atcr_mj.bench.sweeps import kinematic_config

    kin = stage_profile(kinematic_config(0.3), repeats=1)
    phys = stage_profile(configs(1, 0.2, engine="mujoco")[0], repeats=3)
    assert kin["ticks"] == 301 and kin["engine"] == "kinematic" and phys["ticks"] == 21
    for prof in (kin, phys):
        us = prof["us_per_tick"]
        assert set(us) == set(STAGES) | {"total"}
        assert all(us[s] >= 0 for s in STAGES)
        assert sum(us[s] for s in STAGES) == pytest.approx(us["total"], rel=1e-9)
        assert us["controller"] > 0 and us["observer"] > 0 and us["physics"] > 0
    assert phys["us_per_tick"]["plant"] > 0  # reading MuJoCo's state, apart from the step
    # No ordering of stage times is asserted (e.g. EKF sensing > the kinematic copy): on a
    # shared machine one preempted tick reverses it. Ratios belong to `atcr-mj bench`.
    with pytest.raises(ValueError, match="repeats"):
        stage_profile(kinematic_config(0.1), repeats=0)


def test_bench_configs_spread_friction_and_validate_settings():
    cfgs = configs(3, 0.5)
    assert [c.floor.mu for c in cfgs] == pytest.approx([0.3, 0.6, 0.9])
    assert all(c.trolleys == 3 and c.duration == 0.5 for c in cfgs)
    assert naive_loop(cfgs[:1])["loop"] > 0
    with pytest.raises(ValueError):
        run_bench(nsim=0)


def test_bench_circle_trace_for_the_render_rate():
    from atcr_mj.render import video

    tr = circle_trace(duration=1.0, rate=10.0)
    assert tr["q"].shape == (11, 1, 3) and tr["bound"].shape == (11, 1, 3)
    assert not hasattr(video, "circle_trace") and not hasattr(video, "measure_render_fps")


# --- the speed-ups of issue 15 keep every float: blocked/compiled forms against the plain formulas


def _plain_predict(s, P, v, g, h, var):
    """The EKF prediction entry by entry (the formulas of atcr_mj.sensing.ekf), in numpy on
    the component-major ``s`` (4, N), ``P`` (4, 4, N), with ``cos``/``sin`` from ``math``
    (the C library's, as the compiled kernel's)."""
    import math

    import numpy as np

    qv2, ql2, qw2, qb2 = var
    w = g - s[3]
    phi = s[2] + (0.5 * h) * w
    c = np.array([math.cos(x) for x in phi])
    sn = np.array([math.sin(x) for x in phi])
    hvc, hvs = h * v * c, h * v * sn
    s_new = np.stack([s[0] + hvc, s[1] + hvs, s[2] + h * w, s[3]])
    e03, e13 = (0.5 * h) * hvs, (-0.5 * h) * hvc
    A = P.copy()
    A[0] += e03 * P[3] - hvs * P[2]
    A[1] += hvc * P[2] + e13 * P[3]
    A[2] -= h * P[3]
    Pn = A.copy()
    Pn[:, 0] += e03 * A[:, 3] - hvs * A[:, 2]
    Pn[:, 1] += hvc * A[:, 2] + e13 * A[:, 3]
    Pn[:, 2] -= h * A[:, 3]
    alpha, v2h = 0.25 * qw2 * h * h, h * v * v
    Pn[0, 0] += h * ql2 + v2h * (qv2 * c * c + alpha * sn * sn)
    Pn[1, 1] += h * ql2 + v2h * (qv2 * sn * sn + alpha * c * c)
    qxy = ((qv2 - alpha) * v2h) * (c * sn)
    Pn[0, 1] += qxy
    Pn[1, 0] += qxy
    k = 0.5 * qw2 * h
    for i, q in ((0, -k * hvs), (1, k * hvc)):
        Pn[i, 2] += q
        Pn[2, i] += q
    Pn[2, 2] += qw2 * h
    Pn[3, 3] += qb2 * h
    return s_new, Pn


def test_ekf_predict_kernel_equals_the_entrywise_formulas_bit_for_bit():
    import numpy as np

    from atcr_mj.sensing.ekf import predict

    rng = np.random.default_rng(3)
    for n in (1, 50):  # 50: a one-ulp change of one term shows in ~20 % of the rows
        for h in (0.01, 0.002):
            # P of the size of Q (1e-5..1e-3), so that no term of Q is lost in P's rounding
            for scale in (1.0, 1e-5):
                s = rng.normal(size=(4, n))
                A = scale * rng.normal(size=(4, 4, n))
                P = A + A.transpose(1, 0, 2)
                v, g = 2 * rng.normal(size=n), rng.normal(size=n)
                var = (0.02, 0.003, 0.011, 1e-4)
                got = predict(s.T, P.transpose(2, 0, 1), v, g, h, var)
                want = _plain_predict(s, P, v, g, h, var)
                assert got[0].tobytes() == want[0].T.tobytes()
                assert got[1].tobytes() == want[1].transpose(2, 0, 1).tobytes()  # C order


def _plain_pose_update(s, P, z, r):
    """The Kalman update entry by entry in numpy (``s`` (N, 4), ``P`` (N, 4, 4), ``z``
    (N, 3)): S⁻¹ by adjugate / determinant, Joseph form, every sum in index order."""
    import numpy as np

    from atcr_mj.control.kinematics import wrap_angle

    S = P[:, :3, :3].copy()
    for i in range(3):
        S[:, i, i] += r[i]
    (a, b, c), (d, e, f), (g, h, i) = S.transpose(1, 2, 0)
    A_, B_, C_ = e * i - f * h, f * g - d * i, d * h - e * g
    det = a * A_ + b * B_ + c * C_
    adj = [[A_, c * h - b * i, b * f - c * e], [B_, a * i - c * g, c * d - a * f],
           [C_, b * g - a * h, a * e - b * d]]
    Si = [[adj[j][m] / det for m in range(3)] for j in range(3)]
    K = [[P[:, q, 0] * Si[0][m] + P[:, q, 1] * Si[1][m] + P[:, q, 2] * Si[2][m]
          for m in range(3)] for q in range(4)]
    y = [z[:, 0] - s[:, 0], z[:, 1] - s[:, 1], wrap_angle(z[:, 2] - s[:, 2])]
    s_new = np.stack([s[:, q] + K[q][0] * y[0] + K[q][1] * y[1] + K[q][2] * y[2]
                      for q in range(4)], axis=1)
    one = np.ones(len(s))
    A = [[(-K[q][m] + 1.0 if q == m else -K[q][m]) if m < 3 else (one if q == 3 else 0 * one)
          for m in range(4)] for q in range(4)]
    AP = [[A[q][0] * P[:, 0, m] + A[q][1] * P[:, 1, m] + A[q][2] * P[:, 2, m]
           + A[q][3] * P[:, 3, m] for m in range(4)] for q in range(4)]
    Pn = [[(AP[q][0] * A[m][0] + AP[q][1] * A[m][1] + AP[q][2] * A[m][2] + AP[q][3] * A[m][3])
           + ((K[q][0] * r[0]) * K[m][0] + (K[q][1] * r[1]) * K[m][1]
              + (K[q][2] * r[2]) * K[m][2]) for m in range(4)] for q in range(4)]
    out = np.stack([np.stack([0.5 * (Pn[q][m] + Pn[m][q]) for m in range(4)], axis=1)
                    for q in range(4)], axis=1)
    return s_new, out


def test_ekf_update_kernel_equals_the_entrywise_formulas_bit_for_bit():
    import numpy as np

    from atcr_mj.sensing.ekf import pose_update

    rng = np.random.default_rng(4)
    r = np.array([4e-4, 4e-4, 3e-4])
    for n in (1, 50):
        s = rng.normal(size=(n, 4))
        B = 0.03 * rng.normal(size=(n, 4, 4))
        P = B @ B.transpose(0, 2, 1) + 1e-4 * np.eye(4)
        z = s[:, :3] + 0.05 * rng.normal(size=(n, 3))
        z[:, 2] += 6.0  # a heading innovation that wraps
        got, want = pose_update(s, P, z, r), _plain_pose_update(s, P, z, r)
        assert got[0].tobytes() == want[0].tobytes()
        assert got[1].tobytes() == want[1].tobytes()
        assert abs(got[0][:, 2] - s[:, 2]).max() < 0.5  # the innovation was wrapped


def test_kinematic_rk4_in_blocks_equals_stage_by_stage_bit_for_bit():
    import numpy as np

    from atcr_mj.control.disturbance import Disturbance, DisturbanceConfig
    from atcr_mj.control.kinematics import unicycle_rhs
    from atcr_mj.engines.kinematic import KinematicPlant

    cfg = DisturbanceConfig(sines=((0, 0.2, 3.0, 0.1), (2, 0.3, 5.0, 0.0)))
    dist = Disturbance(cfg, 3, seed=1, duration=1.0)
    plant = KinematicPlant(dist, 0.00025)
    q = np.array([[0.1, -0.2, 0.3], [1.0, 2.0, -3.0], [0.0, 0.0, 7.0]])
    plant.reset(q)
    rng = np.random.default_rng(0)
    h, dt, t0 = 0.001, 0.00025, 0.0
    for _ in range(50):
        u = plant.apply(rng.normal(size=(3, 2)), t0)
        plant.advance(h)
        d = dist.at(t0 + 0.5 * dt * np.arange(9))  # the plant's stage times of this period
        for j in range(4):  # the textbook RK4 of q̇ = T(θ) u + d_v(t), stage by stage
            k1 = unicycle_rhs(q, u, d[2 * j])
            k2 = unicycle_rhs(q + 0.5 * dt * k1, u, d[2 * j + 1])
            k3 = unicycle_rhs(q + 0.5 * dt * k2, u, d[2 * j + 1])
            k4 = unicycle_rhs(q + dt * k3, u, d[2 * j + 2])
            q = q + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        t0 = t0 + h
        assert plant.q.tobytes() == q.tobytes()


def test_funnel_prepare_table_equals_the_per_tick_constants_bit_for_bit():
    import numpy as np

    from atcr_mj.control.funnel import Funnel, FunnelConfig

    cfg = FunnelConfig(rho0=(2.0, 0.7, 3.1), rho_inf=(0.03, 0.011, 0.2), k_rho=(0.37, 1.9, 0.8))
    times = np.arange(2001) * 0.01
    grid, plain = Funnel(cfg), Funnel(cfg)
    rho = grid.prepare(times)
    assert rho.tobytes() == np.array([plain.rho(t) for t in times]).tobytes()
    for t in times[::37]:
        for axes in (slice(0, 2), slice(2, 3)):
            got, want = grid._consts(t, axes), plain._consts(t, axes)
            assert [a.tobytes() for a in got] == [a.tobytes() for a in want]


def test_nmpc_share_counts_the_solves_and_their_part_of_the_loop():
    pytest.importorskip("casadi")
    from atcr_mj.bench.nmpc import nmpc_share

    n = nmpc_share(1.0)
    assert n["available"] and n["solves"] == 21  # 20 Hz over 1 s, and the one at t = 0
    assert 0 < n["solve_s_median"] <= n["solve_s_p99"] <= n["solve_s_max"]
    assert 0 < n["share_of_loop"] < 1
