"""Figures and reports from small synthetic traces (no simulation)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from atcr_mj import scenarios
from atcr_mj.render import plots, report
from atcr_mj.trace import Trace

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
RUN_FILES = ("trajectory.png", "errors_funnel.png", "disturbance.png", "inputs.png")
COMPARE_FILES = ("fig2_path.png", "fig3_observers.png", "fig4_tracking.png", "fig5_errors.png",
                 "fig6_boxplots.png", "fig7_funnel.png")


def synthetic(K: int = 300, physics: bool = False, err_scale: float = 0.05,
              seed: int = 0) -> Trace:
    """A circle-tracking trace of ``K`` ticks (``N = 1``) built with ``put``."""
    rng = np.random.default_rng(seed)
    tr = Trace.allocate(K, 1)
    for k in range(K):
        t = k * 0.01
        p_ref = np.array([[np.cos(t), np.sin(t)]])
        e = err_scale * np.array([[np.exp(-t), np.sin(3 * t), 0.1 * np.cos(t)]])
        e += 0.002 * rng.standard_normal((1, 3))
        q = np.concatenate([p_ref + e[:, :2], [[t + np.pi / 2]]], axis=1)
        d = np.array([[0.5 * np.sin(t), 0.5 * np.cos(t), 0.1]])
        extras = {}
        if physics:
            extras = {
                "wheel_speed": 12 + rng.standard_normal((1, 4)),
                "wheel_cmd": np.full((1, 4), 12.5),
                "slip_long": 0.05 * rng.standard_normal((1, 4)),
                "lateral_vel": 0.01 * rng.standard_normal(1),
                "yaw_rate_ratio": 1 + 0.02 * rng.standard_normal(1),
                "saturated": np.array([float(50 < k < 80)]),
                "torque": rng.standard_normal((1, 4)),
                "trolley_xy": np.array([[[2 + 0.001 * k, 0.0], [0.0, 2 - 0.001 * k]]]),
            }
        tr.put(k, t, extras, q=q, p_ref=p_ref, v_ref=np.ones((1, 2)),
               phi=np.array([t + np.pi / 2]), e=e, u=np.array([[1.0, 1.0 + 0.1 * np.sin(t)]]),
               u_applied=np.array([[1.0, 1.0]]), d_true=d,
               d_hat=d * (1 - np.exp(-5 * t)),
               rho=np.array([1.0, 1.0, 1.0]) * (0.1 + np.exp(-t)),
               bound=np.array([0.9, 0.9, 0.5]) * (0.1 + np.exp(-t)))
    return tr


def cfg(controller: str = "ppc", observer: str = "asmdob"):
    c = scenarios.get("paper_circle")
    c.controller, c.observer = controller, observer
    return c


def assert_png(path: Path) -> None:
    assert path.exists(), path
    assert path.read_bytes()[:8] == PNG_MAGIC
    assert path.stat().st_size > 5_000


def test_run_figures_kinematic_has_no_slip(tmp_path: Path) -> None:
    paths = plots.run_figures(synthetic(), cfg(), tmp_path)
    assert sorted(p.name for p in paths) == sorted(RUN_FILES)
    for name in RUN_FILES:
        assert_png(tmp_path / name)
    assert not (tmp_path / "slip.png").exists()


def test_run_figures_physics_extras(tmp_path: Path) -> None:
    paths = plots.run_figures(synthetic(physics=True), cfg(), tmp_path)
    assert {p.name for p in paths} == set(RUN_FILES) | {"slip.png"}
    for p in paths:
        assert_png(p)


def test_run_figures_with_violations_nan_and_fault(tmp_path: Path) -> None:
    tr = synthetic(err_scale=3.0)  # far outside the funnel
    tr.data["e"][-20:] = np.nan
    tr.faults, tr.fault_times = ["non-finite state"], [float(tr.t[-1])]
    for p in plots.run_figures(tr, cfg("smc", "none"), tmp_path):
        assert_png(p)


def test_run_figures_from_saved_trace(tmp_path: Path) -> None:
    synthetic(physics=True).save(tmp_path / "trace.npz")
    tr = Trace.load(tmp_path / "trace.npz")
    names = {p.name for p in plots.run_figures(tr, cfg(), tmp_path)}
    assert "slip.png" in names


def runs_dict() -> dict:
    return {
        "PPC+ASMDOB": (synthetic(err_scale=0.01, seed=1), cfg("ppc", "asmdob")),
        "PPC+ESO": (synthetic(err_scale=0.02, seed=2), cfg("ppc", "eso")),
        "SMC": (synthetic(err_scale=0.5, seed=3, physics=True), cfg("smc", "none")),
        "PID": (synthetic(K=250, err_scale=1.0, seed=4), cfg("pid", "none")),
    }


@pytest.fixture(scope="module")
def compared(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, list[Path]]:
    out = tmp_path_factory.mktemp("compare")
    return out, plots.compare_figures(runs_dict(), out)


def test_compare_figures(compared: tuple[Path, list[Path]]) -> None:
    _, paths = compared
    assert [p.name for p in paths] == list(COMPARE_FILES)
    for p in paths:
        assert_png(p)


def test_compare_figures_without_observers(tmp_path: Path) -> None:
    runs = {"SMC": (synthetic(), cfg("smc", "none"))}
    for p in plots.compare_figures(runs, tmp_path):
        assert_png(p)


def test_method_label_and_colours() -> None:
    assert plots.method_label("ppc", "asmdob") == "PPC+ASMDOB"
    assert plots.method_label("smc", "none") == "SMC"
    assert plots.method_color("PPC+ASMDOB") != plots.method_color("SMC")


def metrics(status: str = "ok", **extra) -> dict:
    m = {
        "scenario": "paper_circle", "engine": "kinematic", "controller": "ppc",
        "observer": "asmdob", "status": status, "duration_s": 10.0, "ticks": 10001,
        "error": {ax: {"rms": 0.1, "max": 0.3, "mean": 0.05} for ax in ("x", "y", "theta")},
        "steady_state": {"from_s": 5.0, "max_abs_xy": 0.01, "rms_xy": 0.005},
        "funnel": {"held": status == "ok", "violations": 0 if status == "ok" else 12,
                   "first_violation_s": None if status == "ok" else 7.25, "min_margin": 0.2},
        "estimation": {"rmse": {"x": 0.01, "y": 0.02, "theta": 0.003}, "settle_s": 0.08,
                       "settle_tol": 0.05},
        "wall_time_s": 6.1, "realtime_factor": 1.6,
    }
    m.update(extra)
    return m


def test_run_report(tmp_path: Path) -> None:
    figs = plots.run_figures(synthetic(), cfg(), tmp_path)
    (tmp_path / "video.mp4").write_bytes(b"\0")
    m = metrics("funnel_violated", slip={"longitudinal_mean": 0.04}, saturation_fraction=0.1)
    path = report.write_run_report(tmp_path, m, figs + [tmp_path / "missing.png"])
    text = path.read_text()
    assert path == tmp_path / "report.md"
    assert "funnel_violated" in text and "7.25" in text
    for f in figs:
        assert f"]({f.name})" in text
    assert "missing.png" not in text
    assert "(video.mp4)" in text
    assert "slip.longitudinal_mean" in text and "saturation_fraction" in text
    assert "slip.lateral_mean" not in text


def test_run_report_fault_and_no_video(tmp_path: Path) -> None:
    m = metrics("diverged", fault={"message": "robot flipped", "time_s": 3.2,
                                   "last_state": [0.0, 1.0, 2.0]})
    text = report.write_run_report(tmp_path, m, []).read_text()
    assert "diverged" in text and "robot flipped" in text
    assert "video.mp4" not in text


def test_run_report_minimal_metrics(tmp_path: Path) -> None:
    text = report.write_run_report(tmp_path, {"status": "ok"}, []).read_text()
    assert "ok" in text


@pytest.mark.parametrize("with_figs", [True, False])
def test_compare_report(tmp_path: Path, compared: tuple[Path, list[Path]],
                        with_figs: bool) -> None:
    if with_figs:
        tmp_path, figs = compared
    else:
        figs = []
    rows = [metrics(), metrics("funnel_violated", controller="smc", observer="none")]
    table = "| method | rms |\n|---|---|\n| PPC+ASMDOB | 0.1 |"
    text = report.write_compare_report(tmp_path, table, rows, figs).read_text()
    assert table in text
    assert "**PPC+ASMDOB**" in text and "**SMC**" in text
    assert "funnel_violated" in text and "observer RMSE" in text
    for name in COMPARE_FILES:
        assert (f"]({name})" in text) == with_figs
