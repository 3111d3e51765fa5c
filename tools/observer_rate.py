"""ASMDOB against an ESO of equal bandwidth, with the observer at the control rate (100 Hz)
and at the physics rate (every 2 ms step, ``observer_rate=physics``).

    python tools/observer_rate.py [scenario ...] > observer_rate.md

Equal bandwidth: the ESO's ``ω_o = 1/λ0`` of the ASMDOB's output filter (the rule the
kinematic study used). Prints one markdown row per scenario and rate: the observers' RMSE
against ``d_true`` per channel and which is better on the sum.
"""

from __future__ import annotations

import sys

from atcr_mj import scenarios
from atcr_mj.run import evaluate, simulate_many


def _cfg(name: str, observer: str, rate: str):
    cfg = scenarios.get(name)
    cfg.observer, cfg.observer_rate = observer, rate
    cfg.eso.omega_o = 1.0 / cfg.asmdob.lambda0
    return cfg


def main(names: list[str]) -> None:
    print("| scenario | observer rate | ASMDOB RMSE x/y/θ | ESO (ω_o = 1/λ0) RMSE x/y/θ | "
          "better |\n|---|---|---|---|---|")
    for name in names or ["tow_circle", "airport_route", "tune_physics"]:
        for rate in ("control", "physics"):
            cfgs = [_cfg(name, obs, rate) for obs in ("asmdob", "eso")]
            m = [evaluate(c, tr, w)["estimation"]["rmse"]
                 for c, (tr, w) in zip(cfgs, simulate_many(cfgs), strict=True)]
            cells = ["/".join(f"{e[a]:.3f}" for a in ("x", "y", "theta")) for e in m]
            total = [sum(e.values()) for e in m]
            better = "ASMDOB" if total[0] < total[1] else "ESO"
            print(f"| {name} | {rate} | {cells[0]} | {cells[1]} | {better} |", flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])
