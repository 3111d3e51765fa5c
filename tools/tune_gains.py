"""How the default gains were chosen: a small grid per method on the held-out scenario
``tune_lemniscate`` (never on ``paper_circle``). Prints the candidates, best first.

    python tools/tune_gains.py ppc|pid|smc|asmdob|eso|heading|physics|... [key=value ...]

Each named set is one sweep (:func:`atcr_mj.sweep.sweep`) of its grid and methods; extra
``key=value`` arguments pin an axis (or a gain) for every candidate, ``controller=`` or
``observer=`` keep the methods that match.

The score is the RMS of the planar error over the run plus the steady-state max error
(from ``steady_from``); candidates that leave the funnel show ``funnel=False``, runs that
failed sort last. The sweep's files go to a temporary folder: every call computes afresh.
"""

from __future__ import annotations

import math
import sys
import tempfile

from atcr_mj import sweep as sw

PPC_ASMDOB, PPC_ESO = [("ppc", "asmdob")], [("ppc", "eso")]
# name: (methods, grid)
GRIDS: dict[str, tuple[list[tuple[str, str]], dict[str, list]]] = {
    "ppc": (PPC_ASMDOB, {"ppc.k1": [2, 5, 10], "ppc.k1_theta": [0, 10, 20],
                         "ppc.eta_floor": [1e-3, 0.05], "ppc.phi_dot": ["analytic", "filter"]}),
    "pid": ([("pid", "none")], {"pid.kp": [2, 4, 8, 16], "pid.ki": [1, 4, 8, 16],
                                "pid.kp_theta": [2, 10, 20]}),
    "smc": ([("smc", "none")], {"smc.k": [2, 4, 8, 16], "smc.K": [0.1, 0.3, 0.6],
                                "smc.lam": [0, 1, 2]}),
    "asmdob": (PPC_ASMDOB, {"asmdob.lambda0": [0.01, 0.02, 0.05], "asmdob.lambda2": [50, 200],
                            "asmdob.kd": [0.8, 1.2]}),
    "eso": (PPC_ESO, {"eso.omega_o": [10, 20, 50, 100, 200]}),
    # heading gain with both observers (the heading funnel needs authority k1_theta·ε·ρ∞
    # above the φ̇ error that the estimate error d̃ causes, about k1·|d̃|/v)
    "heading": (PPC_ASMDOB + PPC_ESO, {"ppc.k1_theta": [20, 50, 100]}),
    # physics (100 Hz, MuJoCo, realistic sensing: the observers see the EKF's estimate, whose
    # 10 Hz fix corrections they must not amplify) on tune_physics
    "physics": (PPC_ASMDOB, {"ppc.k1": [1, 2, 4], "ppc.k1_theta": [4, 8],
                             "asmdob.lambda0": [0.05, 0.2], "asmdob.lambda2": [3, 10],
                             "asmdob.c1": [5, 20]}),
    "physics_pid": ([("pid", "none")], {"pid.kp": [1, 2, 4], "pid.ki": [0.5, 1, 2],
                                        "pid.kp_theta": [2, 4, 8]}),
    "physics_eso": (PPC_ESO, {"eso.omega_o": [2, 5, 10, 20]}),
}
SCENARIO = {"physics": "tune_physics", "physics_pid": "tune_physics",
            "physics_eso": "tune_physics"}


def score(m: dict) -> float:
    """RMS of the planar error plus the steady-state max error (``inf`` if missing)."""
    rms, ss = sw.rms_xy(m), sw.metric(m, ("steady_state", "max_abs_xy"))
    return math.inf if rms is None or ss is None else rms + ss


def candidates(which: str, pins: list[str], out: str) -> list[dict]:
    """The sweep of the named set with ``pins`` (``key=value``) applied, best score first."""
    methods, grid = GRIDS[which]
    for kv in pins:  # e.g. ppc.k1=5 to split a grid over processes
        k, v = kv.split("=", 1)
        if k in ("controller", "observer"):
            methods = [m for m in methods if m[k == "observer"] == v]
        else:
            grid = {**grid, k: [v]}
    rows = sw.sweep(SCENARIO.get(which, "tune_lemniscate"), grid, methods, out=out)
    return sorted(rows, key=lambda r: (r["failed"], score(r["metrics"])))


def line(r: dict, several_methods: bool) -> str:
    """One candidate: its values, its score and its estimation quality."""
    m = r["metrics"]
    head = [f"method={sw.method_of(r)}"] if several_methods else []
    head += [f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}"
             for k, v in r["params"].items()]
    if r["failed"]:
        return " ".join([*head, f"{r['status']}: {r['fault']}"])
    est = m["estimation"]["rmse"]
    return " ".join([*head, f"rms_xy={sw.rms_xy(m):.4f}",
                     f"ss={m['steady_state']['max_abs_xy']:.4f} score={score(m):.4f}",
                     f"funnel={m['funnel']['held']}",
                     f"est=({est['x']:.4f},{est['y']:.4f},{est['theta']:.4f})",
                     f"settle={m['estimation']['settle_s']}"])


def main(which: str, pins: list[str]) -> None:
    with tempfile.TemporaryDirectory(prefix="tune_gains_") as tmp:
        rows = candidates(which, pins, tmp)
    several = len({sw.method_of(r) for r in rows}) > 1
    for r in rows:
        print(line(r, several), flush=True)


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2:])
