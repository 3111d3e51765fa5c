"""The physics acceptance matrix: tow_circle and airport_route over floor μ × trolleys.

    python tools/physics_matrix.py [scenario ...] [floor.mu=0.5] [trolleys=3] > matrix.md

For each scenario it runs one sweep (:func:`atcr_mj.sweep.sweep`) over ``floor.mu`` ×
``trolleys`` (``key=value`` pins an axis: a subset of the matrix) with PPC+ASMDOB, PPC+ESO,
PID and NMPC+ASMDOB (realistic sensing, calibrated mapper at its configured μ) and prints one
markdown row per case: funnel held, steady-state max |e_xy|, RMS of |e_xy| (true pose),
PID/PPC and NMPC/PPC RMS ratios, the NMPC's per-solve wall time and failures, observer RMSE
per channel of the ASMDOB and the ESO, the localisation RMSE and the peak hitch force;
lengths in mm, 3 significant figures (:mod:`atcr_mj.fmt`). The sweep's files (rows, CSV,
heatmaps) go to a temporary folder: every call computes afresh.
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

from atcr_mj import sweep as sw
from atcr_mj.fmt import mm, sig

SCENARIOS = ("tow_circle", "airport_route")
GRID = {"floor.mu": [0.3, 0.5, 0.8], "trolleys": [0, 3]}
METHODS = [("ppc", "asmdob"), ("ppc", "eso"), ("pid", "none"), ("nmpc", "asmdob")]
HEADER = ("| scenario | μ | trolleys | PPC+ASMDOB held | PPC ss max (mm) | PPC RMS (mm) | "
          "PID held | PID ss max (mm) | PID RMS (mm) | PID/PPC RMS | NMPC+ASMDOB held | NMPC ss "
          "max (mm) | NMPC RMS (mm) | NMPC/PPC RMS | NMPC solve median/p99/max (ms), failures | "
          "obs. RMSE x/y/θ ASMDOB (m/s, rad/s) | ESO | loc. RMSE xy (mm) | hitch peak (N) |\n|"
          + "---|" * 19)


def _est(m: dict) -> str:
    e = m["estimation"]["rmse"]
    return "/".join(sig(e[a], 2) for a in ("x", "y", "theta"))


def _solves(m: dict) -> str:
    """The NMPC's per-solve wall time (median/p99/max, ms) and its failure count."""
    s = m.get("nmpc") or {}
    t = s.get("solve_time_s") or {}
    if t.get("median") is None:
        return "—"
    return (f"{sig(t['median'] * 1e3, 2)}/{sig(t['p99'] * 1e3, 2)}/{sig(t['max'] * 1e3, 2)}, "
            f"{s['failures']}")


def table_row(name: str, mu: float, n: int, by_method: dict[str, dict]) -> str:
    """The markdown row of one case from the metrics of its methods (:data:`METHODS`)."""
    ppc, eso, pid, nmpc = (by_method[f"{c}+{o}"] for c, o in METHODS)
    rms_ppc, rms_pid, rms_nmpc = sw.rms_xy(ppc), sw.rms_xy(pid), sw.rms_xy(nmpc)
    yes = {True: "yes", False: "**no**"}
    ratio = None if rms_ppc is None or rms_pid is None else rms_pid / rms_ppc
    ratio_n = None if rms_ppc is None or rms_nmpc is None else rms_nmpc / rms_ppc
    return (f"| {name} | {mu} | {n} | {yes[ppc['funnel']['held']]} | "
            f"{mm(ppc['steady_state']['max_abs_xy'], unit=False)} | {mm(rms_ppc, unit=False)} | "
            f"{yes[pid['funnel']['held']]} | {mm(pid['steady_state']['max_abs_xy'], unit=False)} | "
            f"{mm(rms_pid, unit=False)} | {sig(ratio)} | {yes[nmpc['funnel']['held']]} | "
            f"{mm(nmpc['steady_state']['max_abs_xy'], unit=False)} | "
            f"{mm(rms_nmpc, unit=False)} | {sig(ratio_n)} | {_solves(nmpc)} | "
            f"{_est(ppc)} | {_est(eso)} | "
            f"{mm(ppc['localization']['rmse_xy'], unit=False)} | "
            f"{sig(sw.metric(ppc, ('hitch_force', 'peak')) or 0.0)} |")


def matrix(name: str, out: Path, grid: dict[str, list] = GRID) -> list[str]:
    """One sweep of ``name`` over ``grid`` (:data:`GRID` or a subset) × :data:`METHODS`; its
    table rows."""
    rows = sw.sweep(name, grid, METHODS, out=out)
    cases: dict[tuple, dict[str, dict]] = {}
    for r in rows:
        key = (r["params"]["floor.mu"], r["params"]["trolleys"])
        cases.setdefault(key, {})[sw.method_of(r)] = r["metrics"]
    return [table_row(name, mu, n, cases[mu, n]) for mu in grid["floor.mu"]
            for n in grid["trolleys"]]


def main(args: list[str]) -> None:
    grid = dict(GRID)
    for kv in (a for a in args if "=" in a):  # floor.mu=0.5, trolleys=3
        k, v = kv.split("=", 1)
        grid[k] = [float(v) if k == "floor.mu" else int(v)]
    names = [a for a in args if "=" not in a]
    print(HEADER, flush=True)
    with tempfile.TemporaryDirectory(prefix="physics_matrix_") as tmp:
        for name in names or SCENARIOS:
            for line in matrix(name, Path(tmp) / name, grid):
                print(line, flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])
