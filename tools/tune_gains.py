"""How the default gains were chosen: a small grid per method on the held-out scenario
``tune_lemniscate`` (never on ``paper_circle``). Prints the candidates, best first.

    python tools/tune_gains.py ppc|pid|smc|asmdob|eso|heading|nmpc|physics|... [key=value ...]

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
from atcr_mj.pareto import GRIDS  # name: (methods, grid); shared with `atcr-mj pareto`

SCENARIO = {"physics": "tune_physics", "physics_pid": "tune_physics",
            "physics_eso": "tune_physics", "physics_nmpc": "tune_physics"}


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
