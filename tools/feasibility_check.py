"""Predicted against observed tightest ρ∞ of the paper's PPC (PPC+ASMDOB), per scenario.

    python tools/feasibility_check.py [scenario ...] > feasibility.md

Predicted: ``funnel.feasible_rho_inf`` of one run at the scenario's defaults (the replay of
the error dynamics with the run's own observer and localisation errors,
:mod:`atcr_mj.feasibility`). Observed: the smallest ρ∞ (x and y; θ kept) of a sweep over
``funnel.rho_inf`` at which the funnel held at every tick.
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

from atcr_mj import scenarios
from atcr_mj import sweep as sw
from atcr_mj.run import run

RHO = (0.01, 0.015, 0.02, 0.025, 0.03, 0.04, 0.05, 0.065, 0.08, 0.1, 0.15)


def main(names: list[str]) -> None:
    print("| scenario | predicted ρ∞ (m) | static bound (m) | observed ρ∞ (m) | predicted / "
          "observed |\n|---|---|---|---|---|")
    for name in names or ["tow_circle", "airport_route", "friction_step"]:
        cfg = scenarios.get(name)
        f = run(cfg).metrics["funnel"]
        th = cfg.funnel.rho_inf[2]
        grid = {"funnel.rho_inf": [[r, r, th] for r in RHO]}
        with tempfile.TemporaryDirectory() as tmp:
            rows = sw.sweep(name, grid, [("ppc", "asmdob")], out=Path(tmp) / "s")
        held = sorted(r["params"]["funnel.rho_inf"][0] for r in rows if r["status"] == "ok")
        obs = held[0] if held else float("nan")
        print(f"| {name} | {f['feasible_rho_inf']:.4f} | {f['feasible_rho_inf_static']:.3f} | "
              f"{obs:.3f} | {f['feasible_rho_inf'] / obs:.2f} |", flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])
