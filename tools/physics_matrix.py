"""Issue-3 acceptance matrix: tow_circle and airport_route over floor μ × trolleys.

    python tools/physics_matrix.py [scenario ...] > matrix.txt

For each case it runs PPC+ASMDOB, PPC+ESO and PID (calibrated mapper) and prints one line
per run: funnel held, steady-state max |e_xy|, RMS of |e_xy|, observer RMSE per channel.
"""

from __future__ import annotations

import sys

import numpy as np

from atcr_mj import scenarios
from atcr_mj.run import run

METHODS = (("ppc", "asmdob"), ("ppc", "eso"), ("pid", "none"))


def main(names: list[str]) -> None:
    for name in names or ["tow_circle", "airport_route"]:
        for mu in (0.3, 0.5, 0.8):
            for n in (0, 3):
                for ctrl, obs in METHODS:
                    cfg = scenarios.get(name)
                    cfg.floor.mu, cfg.trolleys = mu, n
                    cfg.controller, cfg.observer = ctrl, obs
                    m = run(cfg).metrics
                    e = m["error"]
                    rms = float(np.hypot(e["x"]["rms"], e["y"]["rms"]))
                    est = m["estimation"]["rmse"]
                    print(f"{name:14s} mu={mu:.1f} trolleys={n} {ctrl}+{obs:6s} "
                          f"status={m['status']:15s} held={m['funnel']['held']!s:5s} "
                          f"first_violation={m['funnel']['first_violation_s']} "
                          f"ss={m['steady_state']['max_abs_xy']:.4f} rms_xy={rms:.4f} "
                          f"est=({est['x']:.3f},{est['y']:.3f},{est['theta']:.3f}) "
                          f"yaw_ratio={m.get('slip', {}).get('yaw_rate_ratio')}", flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])
