"""``atcr-mj bench`` on the command line: arguments, the text report, the entry point."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .common import DEFAULTS, TARGETS
from .timing import run_bench


def format_report(res: dict) -> str:
    """Human-readable lines: config, median timings, ratios against their targets, render."""
    c = res["config"]
    lines = [f"atcr-mj bench: {c['scenario']}, nsim {c['nsim']}, {c['seconds']} s simulated, "
             f"{c['repeats']} repeats, {c['threads_used']} threads of {c['cpus_available']} "
             f"CPUs, mujoco {c['mujoco']}"]
    for name, t in res["timings"].items():
        lines.append(f"  {name:<22} {t['median_loop_s']:8.3f} s  (setup "
                     f"{t['median_setup_s']:.3f} s)")
    for name, val in res["ratios"].items():
        op, goal = TARGETS.get(name, ("", None))
        ok = "" if goal is None else (" ok" if (val <= goal if op == "<=" else val >= goal)
                                      else " MISSED")
        tgt = "" if goal is None else f"  target {op} {goal}{ok}"
        lines.append(f"  {name:<28} {val:6.2f}{tgt}")
    br = res.get("best_ratios", {})
    if br:
        lines.append("  from the fastest repetitions: " + ", ".join(
            f"{k} {v:.2f}" for k, v in br.items()))
    cr = res.get("cpu_ratios", {})
    if cr:
        lines.append("  in CPU seconds (work; robust to other processes): " + ", ".join(
            f"{k} {v:.2f}" for k, v in cr.items()))
    r = res["render"]
    lines.append(f"  render 640x480: {r['fps']:.1f} frames/s ({r['backend']})" if r["available"]
                 else f"  render: unavailable ({r['reason']})")
    return "\n".join(lines)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", type=Path, help="write ratios, timings and config to this file")
    p.add_argument("--nsim", type=int, default=DEFAULTS["nsim"],
                   help="simulations per batch (default %(default)s)")
    p.add_argument("--seconds", type=float, default=DEFAULTS["seconds"],
                   help="simulated seconds per run (default %(default)s)")
    p.add_argument("--repeats", type=int, default=DEFAULTS["repeats"],
                   help="repetitions; ratios use medians (default %(default)s)")
    p.add_argument("--nthread", type=int, default=0,
                   help="threads of the batch, 0 = all CPUs (default %(default)s)")
    p.add_argument("--no-render", action="store_true", help="skip the render frame rate")
    p.add_argument("--render-frames", type=int, default=90, help="frames to time (default 90)")


def cli(args: argparse.Namespace) -> int:
    from ..run import write_json

    res = run_bench(args.nsim, args.seconds, args.repeats, args.nthread,
                    render=not args.no_render, render_frames=args.render_frames,
                    log=lambda m: print(m, file=sys.stderr, flush=True))
    print(format_report(res))
    if args.json:
        write_json(Path(args.json), res)
        print(f"wrote {args.json}")
    return 0
