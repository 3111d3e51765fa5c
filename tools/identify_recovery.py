"""The recovery table of ``atcr-mj identify`` (issue 28): seeded hidden truths, their logs,
the fit, and how often the truth lies inside the stated 95 % interval.

For each seed a :class:`~atcr_mj.identify.generate.Truth` is drawn (speed-loop bandwidth,
rate limit, fix σ and latency, gyro noise and bias, trolley Crr, two floor frictions), a
log is generated (dry and wet floor alone, dry with 3 trolleys, and a held-out dry segment),
``identify(..., replay=True)`` fits it, and the held-out segment is replayed twice: with the
identified twin and with the truth's own parameters (the error floor the log's noise sets).

    .venv/bin/python tools/identify_recovery.py --seeds 20 --out renders/identify-recovery

(``--first-seed 100`` draws seeds 100-119 instead: develop and tune on those, report 0-19.)

writes ``recovery.md`` and ``recovery.json`` into ``--out``.
"""

from __future__ import annotations

import argparse
import json
import math
import tempfile
import time
from pathlib import Path

import numpy as np

from atcr_mj.identify.api import identify
from atcr_mj.identify.generate import Segment, Truth, _robot, generate
from atcr_mj.identify.log import read_log, write_log
from atcr_mj.identify.replay import replay_segment
from atcr_mj.world.trolleys import TrolleyConfig

DEG = math.pi / 180


def draw(seed: int) -> Truth:
    rng = np.random.default_rng(1000 + seed)
    dry, wet = rng.uniform(0.6, 0.9), rng.uniform(0.2, 0.4)
    return Truth(
        segments=(Segment("dry", dry, 0, 30.0), Segment("wet", wet, 0, 25.0),
                  Segment("dry", dry, 3, 30.0), Segment("dry", dry, 0, 20.0)),
        bandwidth_hz=rng.uniform(12.0, 25.0), wheel_accel_max=rng.uniform(20.0, 60.0),
        fix_sigma_xy=rng.uniform(0.005, 0.03), fix_sigma_theta=rng.uniform(0.2, 1.0) * DEG,
        fix_latency=rng.uniform(0.03, 0.15), gyro_noise_density=rng.uniform(0.005, 0.03) * DEG,
        gyro_bias=rng.normal(0.0, 0.1) * DEG, rolling_resistance=rng.uniform(0.01, 0.04),
        seed=seed)


def realised_latency(t: Truth) -> float:
    """The latency the log has: the generator delays each fix by whole ticks,
    ``round(latency/h)`` (:func:`atcr_mj.identify.generate.measure`), so a drawn 0.0428 s is
    0.04 s in the log."""
    return round(t.fix_latency / t.h) * t.h


def truths_of(t: Truth, facts: dict) -> dict[str, float]:
    """The truth of each reported parameter name."""
    robot = _robot(t)
    out = {"speed_kp": robot.speed_kp, "speed_ki": robot.speed_ki,
           "wheel_accel_max": t.wheel_accel_max,
           "gyro_bias": t.gyro_bias, "gyro_noise_density": t.gyro_noise_density,
           "fix_latency": realised_latency(t), "fix_sigma_xy": t.fix_sigma_xy,
           "fix_sigma_theta": t.fix_sigma_theta, "trolley_crr_m": facts["crr_m"]}
    for seg, chi in zip(t.segments[:3], facts["segment_chi"][:3], strict=True):
        out[f"chi[{seg.floor}, {seg.trolleys} trolleys]"] = chi
    return out


def one(seed: int, folder: Path) -> dict:
    t = draw(seed)
    cols, facts = generate(t)
    path = folder / f"log{seed}.npz"
    write_log(path, cols)
    res = identify(path, folder / f"id{seed}", replay=True, verbose=False)
    est = res["estimates"] | {d["name"]: d for d in res["chi"].values()}
    rows = {}
    for name, truth in truths_of(t, facts).items():
        e = est[name]
        rows[name] = {"truth": truth, "value": e["value"], "lo": e["lo"], "hi": e["hi"],
                      "covered": bool(e["value"] is not None and e["lo"] <= truth <= e["hi"]),
                      "reason": e["reason"]}
    log = read_log(path)
    held = res["held_out_segments"][0]
    trolley = TrolleyConfig(mass=t.trolley_mass, rolling_resistance=t.rolling_resistance)
    truth_err = replay_segment(log, held, _robot(t), trolley, t.wheel_accel_max,
                               realised_latency(t))
    twin_err = res["replay"][0]
    return {"seed": seed, "rows": rows, "replay_twin_rms": twin_err["rms_xy"],
            "replay_twin_final": twin_err["final_xy"], "replay_truth_rms": truth_err.rms_xy,
            "replay_truth_final": truth_err.final_xy, "path_m": twin_err["path_m"],
            "replay_twin_spread": twin_err["spread_xy"], "replay_truth_spread": truth_err.spread_xy,
            "gain_iterations": res["gain_iterations"], "dead_ticks": res["dead_ticks"]}


def table(runs: list[dict]) -> str:
    from atcr_mj.fmt import sig

    names = list(runs[0]["rows"])
    s0 = runs[0]["seed"]
    lines = [f"| parameter | truth (seed {s0}) | estimate (seed {s0}) | interval (seed {s0}) | "
             "coverage | median width / truth | median abs error / truth |",
             "|---|---|---|---|---|---|---|"]
    for name in names:
        r0 = runs[0]["rows"][name]
        ok = [r["rows"][name]["covered"] for r in runs]
        ident = sum(r["rows"][name]["value"] is not None for r in runs)
        est = sig(r0["value"]) if r0["value"] is not None else "not identifiable"
        itv = f"[{sig(r0['lo'])}, {sig(r0['hi'])}]" if r0["value"] is not None else ""
        got = [r["rows"][name] for r in runs if r["rows"][name]["value"] is not None]
        width = np.median([(g["hi"] - g["lo"]) / abs(g["truth"]) for g in got]) if got else np.nan
        err = np.median([abs(g["value"] - g["truth"]) / abs(g["truth"]) for g in got]) \
            if got else np.nan
        lines.append(f"| {name} | {sig(r0['truth'])} | {est} | {itv} | {int(sum(ok))}/{len(runs)}"
                     f" ({ident} identified) | {100 * width:.3g} % | {100 * err:.3g} % |")
    twin = np.array([r["replay_twin_rms"] for r in runs])
    spread = np.array([r["replay_truth_spread"] for r in runs])
    lines += ["", "Replay of the held-out segment (RMS position error against the log's fixes). "
              "truth exact: the truth's own parameters, bit-identical to the log's simulation; "
              "truth spread: the truth with its Kp changed by +-1e-4 to +-4e-4 (mean of 8), its "
              "run-to-run spread.", "",
              "| seed | path m | twin mm | truth exact mm | truth spread mm | twin / spread | "
              "twin spread mm |", "|---|---|---|---|---|---|---|"]
    for r in runs:
        lines.append(f"| {r['seed']} | {sig(r['path_m'])} | {sig(1e3 * r['replay_twin_rms'])} | "
                     f"{sig(1e3 * r['replay_truth_rms'])} | "
                     f"{sig(1e3 * r['replay_truth_spread'])} | "
                     f"{sig(r['replay_twin_rms'] / r['replay_truth_spread'])} | "
                     f"{sig(1e3 * r['replay_twin_spread'])} |")
    lines.append(f"\nmedian twin / truth spread {sig(float(np.median(twin / spread)))}, "
                 f"{int(np.sum(twin <= 2 * spread))}/{len(runs)} within 2x")
    return "\n".join(lines) + "\n"


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", type=int, default=20)
    p.add_argument("--first-seed", type=int, default=0,
                   help="the first seed (develop on seeds that are not the reported 0-19)")
    p.add_argument("--out", type=Path, default=Path("renders/identify-recovery"))
    a = p.parse_args()
    a.out.mkdir(parents=True, exist_ok=True)
    runs = []
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        for seed in range(a.first_seed, a.first_seed + a.seeds):
            runs.append(one(seed, Path(tmp)))
            print(f"seed {seed} done ({time.perf_counter() - t0:.0f} s)", flush=True)
    (a.out / "recovery.json").write_text(json.dumps(runs, indent=1, default=float))
    text = table(runs)
    (a.out / "recovery.md").write_text(text)
    print(text)


if __name__ == "__main__":
    main()
