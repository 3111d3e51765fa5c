"""``identify(log, out_dir)``: read a robot log, fit every parameter, write the twin and the
report (what the CLI's ``atcr-mj identify LOG --out DIR`` calls).

Order: the log, the robot spec and ``out_dir`` are checked first (a bad one is a one-line
``ConfigError``, nothing written); then the fits (:mod:`.drive`, :mod:`.chi`,
:mod:`atcr_mj.identify.sensing`, :mod:`.drag`) on the fitted segments (all of them, or with
``replay`` all but the held-out ones, :func:`atcr_mj.identify.replay.held_out`), then the
replay, then the files: ``report.md``, ``residuals.png``, ``identified.json`` (every estimate
and replay error), ``robot.toml``, ``calibration.json`` (when a χ with a known μ is identified)
and ``set.txt`` (:mod:`.twin`).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

from .. import outdir
from ..trace import atomic_write, check_out_dir
from .chi import fit_chi
from .drag import calibrate_drag, fit_drag, physical
from .drive import fit_drive
from .estimate import Estimate
from .gains import twin_gains
from .log import Log, read_log
from .replay import ReplayError, check_replayable, replay_segment
from .sensing import fit_gyro, fit_localisation

OUTPUTS: tuple[str, ...] = ("report.md", "residuals.png", "identified.json", "robot.toml",
                            "calibration.json", "set.txt", outdir.MUJOCO_LOG, outdir.TRACEBACKS,
                            outdir.MANIFEST)


def _geometry(robot: str) -> tuple[float, float, float, int]:
    """``(r, b, wheel speed limit, wheels per side)`` of the robot spec."""
    from ..world.robot import RobotConfig
    from ..world.robot_spec import read_robot_spec

    spec = read_robot_spec(robot)
    limit = RobotConfig(spec=robot).wheel_speed_limit if spec.drive == "harness" \
        else spec.max_wheel_speed
    return spec.wheel_radius, spec.track, float(limit), len(spec.left_actuators)


def fit_all(log: Log, segments: list[int], robot: str = "") -> dict:
    """Every estimate of ``segments`` (no files): ``estimates`` by name, ``chi`` by group,
    the drive fit and the latency cost."""
    r, b, limit, per_side = _geometry(robot)
    drive = fit_drive(log, segments, r, b, limit, per_side)
    chis = fit_chi(log, segments, r, b)
    bias, noise = fit_gyro(log, segments)
    lat, sxy, sth, cost = fit_localisation(log, segments)
    kp, ki, accel, record = twin_gains(log, segments, drive, robot, r, b, limit, per_side)
    drag = fit_drag(log, segments, r)
    est = {e.name: e for e in (kp, ki, accel, drive.torque_limit, drive.omega_n, drive.zeta,
                               bias, noise, lat, sxy, sth,
                               calibrate_drag(drag, log, segments, r,
                                              _drive_config(robot, kp, ki, drive),
                                              float(accel.value)  # type: ignore[arg-type]
                                              if accel.identified else 1e9),
                               physical(drag))}
    return {"estimates": est, "chi": chis, "drive": drive, "cost": cost, "gains": record}


def _drive_config(robot: str, kp: Estimate, ki: Estimate, drive):  # noqa: ANN001, ANN202
    """The twin's robot config with the identified gains and torque limit (defaults where
    not identified)."""
    from ..world.robot import RobotConfig

    cfg = RobotConfig(spec=robot)
    if kp.identified and ki.identified:
        cfg.speed_kp, cfg.speed_ki = float(kp.value), float(ki.value)  # type: ignore[arg-type]
    if drive.torque_limit.identified:
        cfg.wheel_torque_limit = float(drive.torque_limit.value)
    return cfg


def _twin_configs(est: dict[str, Estimate], keys: dict[str, float], robot_toml: str):  # noqa: ANN202
    from ..config import apply_override
    from ..config.schema import ScenarioConfig

    cfg = ScenarioConfig()
    apply_override(cfg, "robot.spec", robot_toml)
    for k, v in keys.items():
        if k.startswith(("robot.", "trolley.")):
            apply_override(cfg, k, repr(v))
    accel = keys.get("mapper.wheel_accel_max", 1e9)
    lat = keys.get("sensing.fix_latency", 0.0)
    return cfg.robot, cfg.trolley, accel, lat


def identify(log_path: str | Path, out_dir: str | Path, robot: str = "",
             replay: bool = False, verbose: bool = True, bag: dict | None = None) -> dict:
    """Identify the plant from ``log_path`` (a CSV/NPZ log or a ROS 2 bag folder, read with
    the options ``bag``: :func:`atcr_mj.identify.bag.read_bag`) into ``out_dir`` (module
    docstring); returns the result as written to ``identified.json``."""
    from ..world.robot_spec import read_robot_spec
    from . import report, twin

    out = Path(out_dir)
    log = read_log(log_path, bag)
    read_robot_spec(robot)
    check_out_dir(out)
    held = check_replayable(log) if replay else []
    fitted = [s for s in log.segments() if s not in held]
    with outdir.claim(out, OUTPUTS, "identify"), outdir.mujoco_log(out):
        fits = fit_all(log, fitted, robot)
        est, chis = fits["estimates"], fits["chi"]
        mus = {g: log.mu_of(next(s for s in fitted if log.group(s) == g)) for g in chis}
        cal = twin.calibration(chis, mus, Path(log_path).name)
        keys = twin.set_keys(est, robot)
        twin.check_keys(keys)
        toml = twin.robot_toml(robot, cal is not None, Path(log_path).name)
        if cal is not None:
            text = json.dumps(cal, indent=2)
            atomic_write(out / "calibration.json", lambda f: f.write(text.encode()))
        atomic_write(out / "robot.toml", lambda f: f.write(toml.encode()))
        atomic_write(out / "set.txt", lambda f: f.write(twin.set_text(keys).encode()))
        errors: list[ReplayError] = []
        if held:
            robot_cfg, trolley_cfg, accel, lat = _twin_configs(est, keys,
                                                               str(out / "robot.toml"))
            errors = [replay_segment(log, s, robot_cfg, trolley_cfg, accel, lat)
                      for s in held]
        notes = _notes(fits, chis, mus, cal)
        order = list(est.values())[:6] + list(chis.values()) + list(est.values())[6:]
        md = report.markdown(Path(log_path).name, order, fitted, held, errors, keys, out,
                             cal is not None, notes)
        atomic_write(out / "report.md", lambda f: f.write(md.encode()))
        report.plot(est, chis, fits["cost"], log.dt, out / "residuals.png")
        result = {"log": str(log_path), "robot": robot, "fitted_segments": fitted,
                  "held_out_segments": held, "dead_ticks": fits["drive"].dead_ticks,
                  "estimates": {k: e.to_dict() for k, e in est.items()},
                  "chi": {f"{f}/{n}": e.to_dict() for (f, n), e in chis.items()},
                  "replay": [r.to_dict() for r in errors], "set": keys,
                  "gain_iterations": fits["gains"],
                  "calibration": cal is not None}
        text = json.dumps(result, indent=2, default=float)
        atomic_write(out / "identified.json", lambda f: f.write(text.encode()))
    if verbose:
        print(summary(result))
    return result


def _notes(fits: dict, chis: dict, mus: dict, cal: dict | None) -> list[str]:
    notes = [f"command-to-wheel dead time: {fits['drive'].dead_ticks} tick(s)."]
    unknown = [f"{f}/{n}" for (f, n), e in chis.items() if e.identified
               and not math.isfinite(mus[(f, n)])]
    if unknown:
        notes.append("chi of " + ", ".join(unknown) + " is not in calibration.json: the log "
                     "gives no mu for that floor (column mu).")
    if cal is None:
        notes.append("no calibration.json: no identified chi with a known mu; the twin runs "
                     "with chi = 1 unless --set mapper.track_factor.")
    if not fits["estimates"]["wheel_torque_limit"].identified:
        notes.append("the twin keeps the robot's default robot.wheel_torque_limit (not "
                     "identified); on a grippy floor skid turns reach it, so a wrong limit "
                     "changes the replay.")
    notes.append("wheel_accel_max goes to mapper.wheel_accel_max, the harness's command rate "
                 "limit; gyro_bias to sensing.gyro_bias as |b| (one log is one draw of the "
                 "turn-on bias).")
    return notes


def summary(result: dict) -> str:
    """One line per parameter (the CLI's output)."""
    lines = []
    for d in list(result["estimates"].values()) + list(result["chi"].values()):
        e = Estimate(**{k: d[k] for k in ("name", "unit", "value", "lo", "hi", "method",
                                          "reason", "remedy", "rms", "n")})
        lines.append(f"{e.name}: {e.text()}")
    for r in result["replay"]:
        lines.append(f"replay segment {r['segment']} ({r['floor']}, {r['trolleys']} trolleys):"
                     f" RMS xy {1e3 * r['rms_xy']:.3g} mm (the twin's own spread "
                     f"{1e3 * r['spread_xy']:.3g} mm), final {1e3 * r['final_xy']:.3g} mm "
                     f"over {r['path_m']:.3g} m")
    return "\n".join(lines)
