"""``atcr-mj calibrate``: measure the skid-steer effective-track factor ``χ(μ)``.

The robot alone is driven open loop over a grid of commands ``(v, ω)`` and floor frictions
``μ`` with the *ideal* track (``χ = 1``: ``V_{l,r} = v ∓ ω b/2``). After the start-up
transient the achieved forward speed and yaw rate are averaged. Under the ICR model of
:mod:`atcr_mj.control.mapper` the achieved yaw rate is ``ω_a = (V_r − V_l)/(χ b)``, so each
run gives ``χ = ω / ω_a``. A quadratic in ``μ`` is fitted to all runs and written to
``models/calibration.json`` (the robot's config), which the mapper then uses by default.
A plot of the measurement and the fit goes to ``renders/calibration/``.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import mujoco
import numpy as np

from .control.mapper import CALIBRATION_FILE, WheelMapper
from .trace import atomic_write
from .world.floor import FloorConfig
from .world.robot import RobotConfig
from .world.scene import build_scene

MUS = (0.1, 0.2, 0.3, 0.4, 0.5, 0.65, 0.8, 0.9)
COMMANDS = ((0.3, 0.5), (0.3, 1.0), (0.6, 0.5), (0.6, 1.0), (0.2, 1.5))


def drive(mu: float, v: float, w: float, chi: float = 1.0, seconds: float = 4.0,
          settle: float = 1.5, robot: RobotConfig | None = None) -> tuple[float, float]:
    """Open-loop drive; return the mean achieved ``(v, ω)`` after ``settle`` seconds."""
    scene = build_scene(robot or RobotConfig(), None, FloorConfig(mu=mu), 0)
    info, m = scene.info, scene.model
    d = scene.make_data()
    mapper = WheelMapper(info.wheel_radius, info.track, chi, 1e9, 1e9, m.opt.timestep)
    mapper.reset(1)
    wheel, *_ = mapper(np.array([[v, w]]))
    d.ctrl[np.asarray(info.wheel_actuator_ids)] = wheel[0]
    steps = int(seconds / m.opt.timestep)
    vs, ws = [], []
    for k in range(steps):
        mujoco.mj_step(m, d)
        if k * m.opt.timestep >= settle:
            lin = info.sensor(d, "base_linvel")
            yaw = d.xmat[info.base_body_id].reshape(3, 3)
            vs.append(float(lin[:2] @ yaw[:2, 0]))
            ws.append(float(info.sensor(d, "base_gyro")[2]))
    return float(np.mean(vs)), float(np.mean(ws))


def calibrate(out_dir: Path = Path("renders/calibration"), path: Path = CALIBRATION_FILE,
              mus=MUS, commands=COMMANDS) -> dict:
    t0 = time.perf_counter()
    rows = []
    for mu in mus:
        for v, w in commands:
            va, wa = drive(mu, v, w)
            rows.append({"mu": mu, "v": v, "w": w, "v_achieved": va, "w_achieved": wa,
                         "yaw_rate_ratio": wa / w, "chi": w / wa})
    mu_arr = np.array([r["mu"] for r in rows])
    chi_arr = np.array([r["chi"] for r in rows])
    poly = np.polyfit(mu_arr, chi_arr, 2)
    resid = chi_arr - np.polyval(poly, mu_arr)
    cal = {
        "model": "chi(mu) = polyval(chi_poly, clip(mu, mu_range)); effective track = chi * b",
        "chi_poly": poly.tolist(),
        "mu_range": [float(min(mus)), float(max(mus))],
        "fit_rms": float(np.sqrt(np.mean(resid**2))),
        "robot": "models/atcr.xml defaults, alone (no trolleys)",
        "rows": rows,
        "wall_time_s": time.perf_counter() - t0,
    }
    text = json.dumps(cal, indent=2)
    atomic_write(path, lambda f: f.write(text.encode()))
    _plot(cal, out_dir)
    return cal


def _plot(cal: dict, out_dir: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir.mkdir(parents=True, exist_ok=True)
    rows = cal["rows"]
    fig, ax = plt.subplots(1, 2, figsize=(9, 3.6), dpi=110)
    for v, w in sorted({(r["v"], r["w"]) for r in rows}):
        sel = [r for r in rows if (r["v"], r["w"]) == (v, w)]
        mu = [r["mu"] for r in sel]
        ax[0].plot(mu, [r["yaw_rate_ratio"] for r in sel], "o-", label=f"v={v}, ω={w}")
        ax[1].plot(mu, [r["chi"] for r in sel], "o", label=f"v={v}, ω={w}")
    mg = np.linspace(*cal["mu_range"], 100)
    ax[1].plot(mg, np.polyval(cal["chi_poly"], mg), "k-", label="quadratic fit")
    ax[0].set(xlabel="floor μ", ylabel="yaw-rate ratio ω_a/ω (ideal track)")
    ax[1].set(xlabel="floor μ", ylabel="effective-track factor χ")
    ax[0].legend(fontsize=7)
    ax[1].legend(fontsize=7)
    for a in ax:
        a.grid(alpha=0.3)
    fig.tight_layout()
    p = out_dir / "calibration.png"
    fig.savefig(p)
    plt.close(fig)
    return p
