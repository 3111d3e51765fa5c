"""How the default gains were chosen: a small grid per method on the held-out scenario
``tune_lemniscate`` (never on ``paper_circle``). Prints one line per candidate.

    python tools/tune_gains.py ppc|pid|smc|asmdob|eso [key=value ...]

Extra ``key=value`` arguments pin an axis (or a gain) for every candidate.

The score is the RMS of the planar error over the run plus the steady-state max error
(from 5 s); candidates that leave the funnel are marked.
"""

from __future__ import annotations

import itertools
import sys

import numpy as np

from atcr_mj import scenarios
from atcr_mj.config import apply_override
from atcr_mj.run import run

GRIDS = {
    "ppc": ("ppc", "asmdob", {"ppc.k1": [2, 5, 10], "ppc.k1_theta": [0, 10, 20],
                               "ppc.eta_floor": [1e-3, 0.05],
                               "ppc.phi_dot": ["analytic", "filter"]}),
    "pid": ("pid", "none", {"pid.kp": [2, 4, 8, 16], "pid.ki": [1, 4, 8, 16],
                             "pid.kp_theta": [2, 10, 20]}),
    "smc": ("smc", "none", {"smc.k": [2, 4, 8, 16], "smc.K": [0.1, 0.3, 0.6],
                             "smc.lam": [0, 1, 2]}),
    "asmdob": ("ppc", "asmdob", {"asmdob.lambda0": [0.01, 0.02, 0.05],
                                  "asmdob.lambda2": [50, 200], "asmdob.kd": [0.8, 1.2]}),
    "eso": ("ppc", "eso", {"eso.omega_o": [10, 20, 50, 100, 200]}),
    # heading gain with both observers (the heading funnel needs authority k1_theta·ε·ρ∞
    # above the φ̇ error that the estimate error d̃ causes, about k1·|d̃|/v)
    "heading": ("ppc", "asmdob", {"observer": ["asmdob", "eso"],
                                   "ppc.k1_theta": [20, 50, 100]}),
    # physics (100 Hz, MuJoCo, realistic sensing: the observers see the EKF's estimate, whose
    # 10 Hz fix corrections they must not amplify) on tune_physics
    "physics": ("ppc", "asmdob", {"ppc.k1": [1, 2, 4], "ppc.k1_theta": [4, 8],
                                   "asmdob.lambda0": [0.05, 0.2], "asmdob.lambda2": [3, 10],
                                   "asmdob.c1": [5, 20]}),
    "physics_pid": ("pid", "none", {"pid.kp": [1, 2, 4], "pid.ki": [0.5, 1, 2],
                                     "pid.kp_theta": [2, 4, 8]}),
    "physics_eso": ("ppc", "eso", {"eso.omega_o": [2, 5, 10, 20]}),
}
SCENARIO = {"physics": "tune_physics", "physics_pid": "tune_physics",
            "physics_eso": "tune_physics"}


def main(which: str, fixed: list[str]) -> None:
    ctrl, obs, grid = GRIDS[which]
    for kv in fixed:  # e.g. ppc.k1=5 to split a grid over processes
        k, v = kv.split("=", 1)
        grid = {**grid, k: [v]}
    keys = list(grid)
    for values in itertools.product(*grid.values()):
        cfg = scenarios.get(SCENARIO.get(which, "tune_lemniscate"))
        cfg.controller, cfg.observer = ctrl, obs
        for k, v in zip(keys, values, strict=True):
            apply_override(cfg, k, str(v))
        m = run(cfg).metrics
        rms = float(np.hypot(m["error"]["x"]["rms"], m["error"]["y"]["rms"]))
        ss = m["steady_state"]["max_abs_xy"]
        est = m["estimation"]["rmse"]
        print(
            " ".join(f"{k}={v}" for k, v in zip(keys, values, strict=True)),
            f"rms_xy={rms:.4f} ss={ss:.4f} score={rms + ss:.4f} funnel={m['funnel']['held']}",
            f"est=({est['x']:.4f},{est['y']:.4f},{est['theta']:.4f})",
            f"settle={m['estimation']['settle_s']}",
            flush=True,
        )


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2:])
