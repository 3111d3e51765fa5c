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
    assert "kinematic_realtime" in text and "target >= 20.0" in text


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


def test_bench_api_without_render():
    res = run_bench(nsim=2, seconds=0.1, repeats=1, render=False, closed_loop_threads=False)
    assert set(RATIOS) <= set(res["ratios"]) and res["render"]["available"] is False
    assert res["timings"]["closed_loop"]["diverged"] == 0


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
