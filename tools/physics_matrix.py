"""The physics acceptance matrix: tow_circle and airport_route over floor μ × trolleys.

    python tools/physics_matrix.py [scenario ...] > matrix.md

For each case it runs PPC+ASMDOB, PPC+ESO and PID (realistic sensing, calibrated mapper at
its configured μ) and prints one markdown row per case: funnel held, steady-state max |e_xy|,
RMS of |e_xy| (true pose), PID/PPC RMS ratio, observer RMSE per channel of the ASMDOB and the
ESO, the localisation RMSE and the peak hitch force.
"""

from __future__ import annotations

import sys

import numpy as np

from atcr_mj import scenarios
from atcr_mj.run import evaluate, simulate_many

METHODS = (("ppc", "asmdob"), ("ppc", "eso"), ("pid", "none"))
HEADER = ("| scenario | μ | trolleys | PPC+ASMDOB held | PPC ss max | PPC RMS | PID held | PID ss "
          "max | PID RMS | PID/PPC RMS | obs. RMSE x/y/θ ASMDOB | ESO | loc. RMSE xy | hitch peak "
          "(N) |\n|" + "---|" * 14)


def _rms(m: dict) -> float:
    return float(np.hypot(m["error"]["x"]["rms"], m["error"]["y"]["rms"]))


def _est(m: dict) -> str:
    e = m["estimation"]["rmse"]
    return f"{e['x']:.3f}/{e['y']:.3f}/{e['theta']:.3f}"


def case(name: str, mu: float, n: int) -> str:
    cfgs = []
    for ctrl, obs in METHODS:
        cfg = scenarios.get(name)
        cfg.floor.mu, cfg.trolleys = mu, n
        cfg.controller, cfg.observer = ctrl, obs
        cfgs.append(cfg)
    ms = [evaluate(c, tr, w) for c, (tr, w) in zip(cfgs, simulate_many(cfgs), strict=True)]
    ppc, eso, pid = ms
    yes = {True: "yes", False: "**no**"}
    return (f"| {name} | {mu} | {n} | {yes[ppc['funnel']['held']]} | "
            f"{ppc['steady_state']['max_abs_xy']:.4f} | {_rms(ppc):.4f} | "
            f"{yes[pid['funnel']['held']]} | {pid['steady_state']['max_abs_xy']:.4f} | "
            f"{_rms(pid):.4f} | {_rms(pid) / _rms(ppc):.2f} | {_est(ppc)} | {_est(eso)} | "
            f"{ppc['localization']['rmse_xy']:.4f} | "
            f"{ppc.get('hitch_force', {}).get('peak', 0.0):.0f} |")


def main(names: list[str]) -> None:
    print(HEADER, flush=True)
    for name in names or ["tow_circle", "airport_route"]:
        for mu in (0.3, 0.5, 0.8):
            for n in (0, 3):
                print(case(name, mu, n), flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])
