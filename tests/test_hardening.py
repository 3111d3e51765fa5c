"""Issue 25 (hardening, round two): the items that are not one row of the input table of
tests/test_cli_inputs.py: the environment's errors, the Python API's exceptions, and the
wrong acceptances that need a run to show.

The adversarial inputs of the test suite (counted at issue 25's close; recount with
``pytest --collect-only -q -m "" tests`` and the table tests below): 287 table rows, each a bad
or edge input with its expected refusal or handling — test_cli_inputs::test_input 111,
test_reliability::test_bad_input_exit_2_... 56, test_sensing::test_config_check_names_the_field
18, test_robot_spec (bad spec 15, missing name 3), test_sweep (grid errors 11, bad sweep 7),
test_fuzz_set::test_known_edges 10, test_video::test_video_config_check 9, this module's
Python API cases 9, test_cli::test_bad_input 8, test_env (config 7, actions 4),
test_exit_clip::test_bad_clip_input 6, test_plugins::test_a_bad_file_spec 5,
test_collect::test_bad_cycle_configs 5, test_world::test_invalid_trolley_count 3 — plus about
25 single tests of this module and test_outdir (full disk, user files under every command,
NaN to the wheels, a diverged calibration, mixed folders), and 760 generated ones per full
run (slow tier): 360 ``--set`` values (test_fuzz_set) and 400 files (test_fuzz_files: 200
boxes, 200 robot specs)."""

from __future__ import annotations

import errno
import os

import pytest

from atcr_mj import outdir
from atcr_mj.cli import EXIT_ENVIRONMENT, main

SHORT = ["--set", "duration=0.05"]


def _full_disk(monkeypatch, module, name: str) -> None:
    """Make ``module.name`` raise what a full disk raises (ENOSPC, naming the file)."""

    def full(path, *args, **kwargs):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(path))

    monkeypatch.setattr(module, name, full)


def test_a_full_disk_during_a_run_is_an_environment_error_naming_the_path(
        tmp_path, capsys, monkeypatch):
    _full_disk(monkeypatch, outdir, "create_temp")
    out = tmp_path / "out"
    rc = main(["run", "paper_circle", "--no-render", *SHORT, "--out", str(out), "-q"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == EXIT_ENVIRONMENT == 5
    assert len(err) == 1 and err[0].startswith("atcr-mj: environment error: No space left on "
                                               f"device: {out}"), err
    assert not list(out.glob("atcr-mj-traceback-*"))  # not a bug: no traceback file


def test_a_full_disk_during_a_sweep_leaves_no_empty_traceback_and_resumes(
        tmp_path, capsys, monkeypatch):
    from atcr_mj.sweep import store

    out = tmp_path / "sweep"
    argv = ["sweep", "paper_circle", "--grid", "ppc.k1=1,2", *SHORT, "--out", str(out),
            "-q", "--method", "ppc+asmdob"]
    with monkeypatch.context() as m:
        _full_disk(m, store, "append_rows")
        assert main(argv) == EXIT_ENVIRONMENT
    err = capsys.readouterr().err
    assert "environment error: No space left on device" in err and "rows.jsonl" in err, err
    assert [p for p in out.iterdir() if p.name.startswith("atcr-mj-traceback")] == []
    assert main(argv) == 0  # the disk has room again: the sweep resumes and finishes


def _paper(**sets):
    from atcr_mj import scenarios
    from atcr_mj.config import apply_override

    cfg = scenarios.get("paper_circle")
    for k, v in sets.items():
        apply_override(cfg, k.replace("__", "."), str(v))
    return cfg


def _edit(cfg, path: str, value):
    obj = cfg
    *parents, leaf = path.split(".")
    for p in parents:
        obj = getattr(obj, p)
    setattr(obj, leaf, value)
    return cfg


API_CASES = [  # (a call of the Python API, the field its ConfigError names)
    (lambda tmp: __import__("atcr_mj.run").run.run(_edit(_paper(), "funnel.rho_inf", (1, 2))),
     "funnel.rho_inf"),
    (lambda tmp: __import__("atcr_mj.run").run.run(
        _edit(_paper(), "funnel.rho_inf", ((1, 2), 3, 4))), "funnel.rho_inf"),
    (lambda tmp: __import__("atcr_mj.run").run.simulate(_edit(_paper(), "duration", "3")),
     "duration"),
    (lambda tmp: __import__("atcr_mj.run").run.simulate(_edit(_paper(), "floor.patches", 5)),
     "floor.patches"),
    (lambda tmp: __import__("atcr_mj.run").run.run(_paper(duration=0.01), out_dir=tmp / "f"),
     "out_dir"),
    (lambda tmp: __import__("atcr_mj.sweep").sweep.sweep("paper_circle", [0.3, 0.5],
                                                         [("ppc", "asmdob")]), "grid"),
    (lambda tmp: __import__("atcr_mj.sweep").sweep.sweep("paper_circle", {"ppc.k1": 3},
                                                         [("ppc", "asmdob")]), "grid"),
    (lambda tmp: __import__("atcr_mj.sweep").sweep.sweep("paper_circle", {"ppc.k1": [1, 2]},
                                                         "ppc+asmdob"), "methods"),
    (lambda tmp: __import__("atcr_mj.verify").verify.verify("paper_circle", samples=2,
                                                            methods="ppc+asmdob"), "methods"),
]


@pytest.mark.parametrize("call,field", API_CASES, ids=[c[1] + str(i) for i, c in
                                                       enumerate(API_CASES)])
def test_the_python_api_raises_config_errors_naming_the_field(tmp_path, call, field):
    from atcr_mj.errors import ConfigError

    (tmp_path / "f").write_text("a file")
    with pytest.raises(ConfigError) as info:
        call(tmp_path)
    assert info.value.field == field, str(info.value)
    assert (tmp_path / "f").read_text() == "a file"


USER_FILES = {"report.md": "my report", "video.mp4": "my video", "notes.txt": "my notes"}
FAST = ["--set", "duration=0.05", "-q"]
COMMANDS = {  # every command that owns an output folder, as short as it gets
    "run": ["run", "paper_circle", "--no-render", *FAST],
    "compare": ["compare", "paper_circle", "--no-render", *FAST],
    "sweep": ["sweep", "paper_circle", "--grid", "ppc.k1=1,2", "--method", "ppc+asmdob",
              *FAST],
    "verify": ["verify", "paper_circle", "--samples", "2", "--duration", "0.05", "--method",
               "ppc+asmdob", "-q"],
    "calibrate": ["calibrate", "-q"],
    "pareto": ["pareto", "paper_circle", "--quick", "--method", "ppc+asmdob", *FAST],
    "identify": ["identify", "{log}", "-q"],  # {log}: a 12 s log written by _robot_log
}


def _robot_log(path):
    """A 12 s log of a kinematic skid-steer (2 s still, then speed steps and turns) with
    delayed noisy fixes: enough for ``identify`` to fit and write its files."""
    import numpy as np

    from atcr_mj.identify.log import write_log

    rng = np.random.default_rng(0)
    h, n, r, b = 0.01, 1200, 0.08, 0.38
    u = np.zeros((n, 2))
    for k in range(200, n, 150):
        u[k:k + 150] = (rng.uniform(0.2, 0.8), rng.choice([0.0, -0.6, 0.6]))
    wl, wr = (u[:, 0] - u[:, 1] * b / 2) / r, (u[:, 0] + u[:, 1] * b / 2) / r
    th = np.cumsum(r * (wr - wl) / (2.5 * b)) * h
    v = r * (wl + wr) / 2
    x, y = np.cumsum(v * np.cos(th)) * h, np.cumsum(v * np.sin(th)) * h
    gyro = np.r_[0.0, np.diff(th) / h] + 3e-3 * rng.standard_normal(n)
    fix = np.full((n, 3), np.nan)
    fix[8::10] = np.c_[x, y, th][:-8:10] + 0.01 * rng.standard_normal((len(fix[8::10]), 3))
    return write_log(path, {
        "t": h * np.arange(n), "segment": np.zeros(n), "floor": np.full(n, "dry"),
        "mu": np.full(n, 0.8), "trolleys": np.zeros(n), "cmd_v": u[:, 0], "cmd_w": u[:, 1],
        "wheel_l": wl, "wheel_r": wr, "odom_x": x, "odom_y": y, "odom_th": th, "gyro_z": gyro,
        "fix_x": fix[:, 0], "fix_y": fix[:, 1], "fix_th": fix[:, 2]})


@pytest.mark.parametrize("command", [  # >= 1.5 s each but run and calibrate
    pytest.param(c, marks=() if c in ("run", "calibrate") else pytest.mark.slow)
    for c in COMMANDS])
def test_a_users_file_survives_every_command(tmp_path, capsys, command):
    """A folder that no atcr-mj command wrote (no manifest) is refused, naming its files;
    with --force the command writes its own files and the user's stay (issue 25)."""
    out = tmp_path / "mine"
    out.mkdir()
    for name, text in USER_FILES.items():
        (out / name).write_text(text)
    argv = [str(_robot_log(tmp_path / "log.npz")) if a == "{log}" else a
            for a in COMMANDS[command]] + ["--out", str(out)]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "is not empty and no atcr-mj command wrote it" in err
    assert "notes.txt, report.md, video.mp4" in err and "--force" in err
    assert sorted(p.name for p in out.iterdir()) == sorted(USER_FILES)
    if command == "calibrate":  # the measurement takes a minute: the refusal is the point
        return
    assert main([*argv, "--force"]) == 0
    written = set(outdir.read_manifest(out)["files"])
    # --force replaces only the files the command writes (a --no-render run, a compare and
    # identify write report.md, issue 25); every other file of the user's stays, unlisted
    replaced = {"report.md"} if command in ("run", "compare", "identify") else set()
    assert written and written & set(USER_FILES) == replaced
    kept = {n: t for n, t in USER_FILES.items() if n not in replaced}
    for name, text in kept.items():
        assert (out / name).read_text() == text, name
    assert main(argv) == 0  # the folder is now the command's own: no --force needed
    assert all((out / n).read_text() == t for n, t in kept.items())
    capsys.readouterr()


DIFFDRIVE = os.path.join(os.path.dirname(__file__), "assets", "diffdrive", "diffdrive.toml")


@pytest.fixture
def nan_to_the_wheels(monkeypatch):
    """The wheel mapper sends NaN to the wheels (what a robot spec with track = 1e308 did):
    MuJoCo warns (bad ctrl), zeroes the command, and the robot stands still."""
    import numpy as np

    from atcr_mj.control import mapper

    real = mapper.WheelMapper.__call__

    def nan(self, u):
        wheel, *rest = real(self, u)
        return (np.full_like(wheel, np.nan), *rest)

    monkeypatch.setattr(mapper.WheelMapper, "__call__", nan)


@pytest.mark.parametrize("engine", ["mujoco", "batch"])
def test_a_run_with_a_mujoco_warning_is_diverged(tmp_path, capsys, nan_to_the_wheels, engine):
    """docs/exit-codes.md: any MuJoCo warning ends the run as diverged (issue 25: it was status=ok,
    exit 0); it diverged at its first tick, so its estimate has no settle time."""
    import json

    out = tmp_path / "out"
    rc = main(["run", "tow_circle", "--engine", engine, "--no-render", "--set", "trolleys=0",
               "--set", f"robot.spec={DIFFDRIVE}", "--set", "duration=0.2", "--out", str(out),
               "-q"])
    m = json.loads((out / "metrics.json").read_text())
    assert rc == 3 and m["status"] == "diverged", m["status"]
    assert m["fault"]["message"].startswith("MuJoCo warning: bad ctrl"), m["fault"]
    assert m["estimation"]["settle_s"] is None and m["estimation"]["settled"] is False
    capsys.readouterr()


def test_calibrate_writes_no_chi_from_a_diverged_drive(tmp_path, capsys, nan_to_the_wheels):
    """Issue 25: calibrate wrote chi = 1.6e14 from a drive that MuJoCo warned about."""
    out = tmp_path / "cal"
    rc = main(["calibrate", "--set", f"robot.spec={DIFFDRIVE}", "--out", str(out), "-q"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 3, err
    assert len(err) == 1 and "diverged (MuJoCo warning: bad ctrl" in err[0], err
    assert "no calibration written" in err[0]
    assert not (out / "calibration.json").exists()


def test_the_diffdrive_example_ships_its_calibration_and_a_missing_one_is_one_warning(
        tmp_path, capsys):
    """Issue 25: diffdrive.toml named a calibration.json that was not shipped, so the README's
    example silently ran with chi = 1. It is shipped; a missing one is one warning line."""
    import shutil

    from atcr_mj.world.robot_spec import read_robot_spec

    shipped = read_robot_spec(DIFFDRIVE).load_calibration()
    assert shipped is not None and 0.85 < shipped["chi_poly"][-1] < 1.0
    folder = tmp_path / "dd"
    shutil.copytree(os.path.dirname(DIFFDRIVE), folder)
    (folder / "calibration.json").unlink()
    spec = folder / "diffdrive.toml"
    argv = ["run", "tow_circle", "--no-render", "--set", "trolleys=0", "--set",
            f"robot.spec={spec}", "--set", "duration=0.1", "-q"]
    assert main([*argv, "--set", "mapper.track_factor=1.0", "--out", str(tmp_path / "b")]) == 0
    assert capsys.readouterr().err == ""  # a chi given by hand needs no calibration
    assert main([*argv, "--out", str(tmp_path / "a")]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("atcr-mj: warning: robot.spec: calibration.json")
    assert "chi = 1" in err[0] and "--install" in err[0], err


@pytest.mark.parametrize(("robot", "chis", "words", "atcr"), [
    ("models/atcr.xml defaults, alone", [2.1, 2.9, 3.6], "above the rigid Coulomb value 1.623"
     ", rising with mu", True),
    ("robot.spec jackal.toml, alone", [1.06, 1.3, 1.52], "on both sides of", False),
    ("robot.spec jackal.toml, alone", [1.06, 1.2, 1.3], "below the rigid Coulomb", False),
    ("models/atcr.xml defaults, alone", [1.0, 1.2, 1.3], "below the rigid Coulomb", False),
    ("models/atcr.xml defaults, alone", [1.46, 2.9, 3.6], "on both sides of the rigid Coulomb "
     "value 1.623, rising with mu", True),  # the shipped ATCR: below Coulomb at mu 0.1 only
])
def test_calibrate_explains_only_what_it_measured(robot, chis, words, atcr):
    """Issue 25: calibrate printed the ATCR's sticking-wheel prose for every robot, also where
    the measured chi was below Coulomb's (a Jackal-class robot: 1.06-1.52 against 1.49)."""
    from atcr_mj.calibrate import summary

    cal = {"coulomb_chi": 1.623 if "atcr" in robot else 1.49, "coulomb_chi_by_command": {},
           "robot": robot, "by_trolleys": {"0": {"chi_by_mu": dict(zip(
               ("0.2", "0.5", "0.8"), chis, strict=True))}}}
    last = summary(cal).splitlines()[-1]
    assert words in last and last.startswith(f"measured chi {min(chis):.3f}-{max(chis):.3f}")
    assert ("low-inertia wheels stick" in last) is atcr


@pytest.mark.slow
def test_calibrate_runs_small_with_its_options(tmp_path, capsys):
    out = tmp_path / "cal"
    assert main(["calibrate", "--mu", "0.3,0.5,0.8", "--trolleys", "0", "--seconds", "2",
                 "--out", str(out), "-q"]) == 0
    import json

    cal = json.loads((out / "calibration.json").read_text())
    assert cal["mu_range"] == [0.3, 0.8] and list(cal["by_trolleys"]) == ["0"]
    assert len(cal["rows"]) == 3 * 5  # three frictions, the five commands
    capsys.readouterr()


def test_the_readme_counts_the_scenarios_and_each_has_its_script():
    """Issue 25: the README said 'seven scenarios' where `list` showed more (the sentence is
    in docs/getting-started.md now)."""
    import re
    from pathlib import Path

    from atcr_mj import scenarios

    root = Path(__file__).resolve().parents[1]
    words = ("one two three four five six seven eight nine ten eleven twelve").split()
    said = re.search(r"one script for each of the (\w+) scenarios",
                     (root / "docs" / "getting-started.md").read_text()).group(1)
    assert said == words[len(scenarios.REGISTRY) - 1]
    assert all((root / "scenarios" / f"{n}.py").is_file() for n in scenarios.REGISTRY)


@pytest.mark.parametrize("name", ["tow_circle", "paper_circle"])
def test_a_scenario_scripts_help_has_no_positional_scenario(name, capsys):
    """Issue 25: scenarios/*.py --help showed a positional 'scenario' the script rejects."""
    from atcr_mj.cli import script

    command = "compare" if name == "paper_circle" else "run"
    assert script(command, name, ["--help"]) == 0
    out = capsys.readouterr().out
    assert out.startswith(f"usage: scenarios/{name}.py [-h]")
    assert "scenario" not in out.split("options:")[0].replace(f"scenarios/{name}.py", "")


def test_compare_prints_each_methods_status_and_its_csv_has_units(tmp_path, capsys):
    """Issue 25: compare printed no status per method; table.csv (metres) had no units while
    table.md is in mm."""
    import csv

    out = tmp_path / "cmp"
    assert main(["compare", "paper_circle", "--no-render", "--set", "duration=0.05", "-q",
                 "--out", str(out)]) == 0
    lines = capsys.readouterr().out.splitlines()
    status = [ln for ln in lines if ": status=" in ln]
    assert [ln.split(":")[0] for ln in status] == ["PPC+ASMDOB", "PPC+ESO", "SMC", "PID",
                                                   "NMPC+ASMDOB"], lines
    assert all(ln.split("=")[1] in ("ok", "funnel_violated", "diverged") for ln in status)
    with (out / "table.csv").open() as f:
        head = next(csv.reader(f))
    assert head[0] == "method" and all(h.endswith(" (m)") for h in head[1:]), head
    assert "| Method | x RMS (mm)" in (out / "table.md").read_text()


@pytest.mark.slow
def test_verify_prints_no_line_over_100_characters(tmp_path, capsys):
    """Issue 25: verify printed its Markdown table, lines of over 200 characters."""
    out = tmp_path / "v"
    assert main(["verify", "paper_circle", "--samples", "2", "--duration", "0.05", "-q",
                 "--method", "ppc+asmdob,ppc+eso,pid+none", "--out", str(out)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines and max(len(ln) for ln in lines if not ln.startswith("-> ")) <= 100, lines
    assert any(ln.startswith("claim 4: steady-state error small") for ln in lines)
    assert "| # |" in (out / "claims.md").read_text()  # the full table is the report's


def test_help_config_has_a_source_column_and_aligned_meanings(capsys):
    """Issue 25: --help-config had no source column, and a meaning's continuation lines
    started under the type column."""
    assert main(["run", "tow_circle", "--help-config", "--set", "duration=3"]) == 0
    lines = capsys.readouterr().out.splitlines()
    rows = {ln.split()[0]: ln.split()[2] for ln in lines if ln[:1].strip()}
    assert rows["key"] == "source"
    assert (rows["duration"], rows["trolleys"], rows["video.fps"]) == ("--set", "scenario",
                                                                     "default"), rows
    meaning = [ln for ln in lines if not ln[:1].strip()]
    assert meaning and all(ln.startswith("    ") and ln[4] != " " for ln in meaning)
    assert max(len(ln) for ln in lines) <= 100


@pytest.mark.slow
def test_pareto_takes_set_and_seed_for_every_run(tmp_path, capsys):
    """Issue 25: pareto had no --set, --seed or --yes (pareto collect_cycle --quick: 34 s)."""
    import json

    out = tmp_path / "p"
    assert main(["pareto", "paper_circle", "--quick", "--method", "ppc+asmdob", "--set",
                 "duration=0.3", "--seed", "3", "--out", str(out), "-q"]) == 0
    data = json.loads((out / "pareto.json").read_text())
    assert data["fixed"] == {"duration": "0.3"} and data["seed"] == 3  # as --set gave it
    (sweep,) = [p for p in (out / "sweeps").iterdir() if p.is_dir()]
    rows = [json.loads(ln) for ln in (sweep / "rows.jsonl").read_text().splitlines()]
    assert rows and all(r["metrics"]["duration_s"] == pytest.approx(0.3) for r in rows)
    assert all(r["seed"] == 3 for r in rows)
    capsys.readouterr()


def test_an_address_that_does_not_answer_fails_within_the_stated_timeout(monkeypatch):
    """Issue 25: sweep --backend ray --address 127.0.0.1:1 waited for over 120 s; a cluster
    that cannot be reached fails within CONNECT_TIMEOUT_S, naming the address."""
    import socket

    from atcr_mj.errors import ConfigError
    from atcr_mj.sweep import ray_backend

    asked = []

    def silent(where, timeout):
        asked.append((where, timeout))
        raise TimeoutError("timed out")

    monkeypatch.setattr(socket, "create_connection", silent)
    with pytest.raises(ConfigError) as info:
        ray_backend.probe("ray://head.example:10001")
    assert asked == [(("head.example", 10001), ray_backend.CONNECT_TIMEOUT_S)]
    assert str(info.value) == ("--address: cannot reach the Ray cluster at "
                               "ray://head.example:10001 within 10 s (timed out); allowed: the "
                               "address of a running Ray head, or no --address for a local "
                               "cluster")
    ray_backend.probe("auto")  # Ray's own addresses are Ray's to resolve
