"""The error-against-effort figure of :func:`atcr_mj.pareto.pareto`.

    pareto_figure(data, Path("renders/paper_circle/pareto/pareto.png"))

One colour per method (the fixed method colours of :mod:`.plot_common`): every candidate of its
gain grid as a dot, its Pareto front as a step line, its default gains as a large marker
(star); the front over all methods as a dashed black line. Log axes when a range spans more
than a decade. Points far off the front (error above ``OFF_SCALE`` × the worst error on the
front over all methods, e.g. a method that lost the path) would squash the rest: they are
drawn as hollow triangles at the top edge and listed in a note.
"""

from __future__ import annotations

from pathlib import Path

from ..fmt import sig
from .plot_common import method_color, method_label, plt, save

OFF_SCALE = 5.0


def pareto_figure(data: dict, path: Path) -> Path:
    """Draw ``data`` (what ``pareto.json`` holds) into ``path``; returns ``path``."""
    fig, ax = plt.subplots(figsize=(9.0, 6.5))
    g = data["global_front"]
    cap = OFF_SCALE * max((p["error"] for p in g), default=float("inf"))
    errs, effs, off = [], [], []
    for i, (m, md) in enumerate(data["methods"].items()):
        label = method_label(*m.split("+"))
        col = method_color(label, i)
        good = [p for p in md["points"] if not p["failed"]]
        n_good = len(good)
        off += [(label, col, p) for p in good if p["error"] > cap]
        good = [p for p in good if p["error"] <= cap]
        errs += [p["error"] for p in good]
        effs += [p["effort"] for p in good]
        ax.scatter([p["effort"] for p in good], [p["error"] for p in good], s=14, color=col,
                   alpha=0.45, linewidths=0)
        fr = [p for p in md["front"] if p["error"] <= cap]
        ax.step([p["effort"] for p in fr], [p["error"] for p in fr], where="post", color=col,
                lw=1.6, label=f"{label} front ({n_good} gains)")
        d = md["default"]
        if not d["failed"] and d["error"] <= cap:
            ax.scatter([d["effort"]], [d["error"]], marker="*", s=260, color=col,
                       edgecolors="black", linewidths=0.8, zorder=5,
                       label=f"{label} default ({sig(d['error'])} m, {sig(d['effort'])})")
    ax.step([p["effort"] for p in g], [p["error"] for p in g], where="post", color="black",
            ls="--", lw=1.0, label="front over all methods")
    if effs and min(effs) > 0 and max(effs) / min(effs) > 10:
        ax.set_xscale("log")
    if errs and min(errs) > 0 and max(errs) / min(errs) > 10:
        ax.set_yscale("log")
    if off:
        lo, hi = ax.get_xlim()
        top = ax.get_ylim()[1]
        ax.autoscale(False)
        notes = []
        for label, col, p in off:
            x = min(max(p["effort"], lo), hi)
            ax.scatter([x], [top], marker="^", s=120 if p["default"] else 40, facecolors="none",
                       edgecolors=col, linewidths=1.5, clip_on=False, zorder=6)
            notes.append(f"{label}{' default' if p['default'] else ''}: error {sig(p['error'])} m,"
                         f" effort {sig(p['effort'])}")
        shown = notes[:6] + ([f"... and {len(notes) - 6} more"] if len(notes) > 6 else [])
        ax.text(0.99, 0.02, "off scale (triangles at the top edge):\n" + "\n".join(shown),
                transform=ax.transAxes, ha="right", va="bottom", fontsize=8,
                bbox={"facecolor": "white", "alpha": 0.8, "edgecolor": "0.7"})
    ax.set_xlabel(f"effort: {data['effort']}")
    ax.set_ylabel(data["error"])
    ax.set_title(f"{data['scenario']} ({data['engine']}): error against effort over each "
                 f"method's gain grid{' (quick subset)' if data['quick'] else ''}", fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8, loc="best")
    return save(fig, path)
