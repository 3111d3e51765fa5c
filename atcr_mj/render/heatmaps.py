"""Heatmaps of a parameter sweep: funnel held, steady-state and RMS error over two axes.

    heatmap(spec, records, "ppc+asmdob", Path("renders/tow_circle/sweep/heatmap.png"))

``spec`` and ``records`` are those of :mod:`atcr_mj.sweep` (``sweep.json`` holds both). The
first grid axis is x, the second y; further axes and repeats are averaged per cell. With one
axis the panels are line plots. A panel with no value at all says why (:func:`empty_reason`,
e.g. runs shorter than ``steady_from`` have no steady-state window) instead of a colour bar.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..fmt import given
from ..sweep.grid import fmt
from ..sweep.record import method_of, metric, rms_xy
from ..trace import atomic_write

if TYPE_CHECKING:
    from matplotlib.figure import Figure

PANELS = (("held", "funnel held (fraction)"), ("ss", "steady-state max |e_xy| (m)"),
          ("rms", "RMS |e_xy| (m), whole run"))


def _short(v: float) -> str:
    """At most ~5 characters: ``12``, ``0.34``, ``9.1e-4``."""
    if v == 0 or 0.01 <= abs(v) < 100:
        return f"{v:.2g}"
    m, e = f"{v:.1e}".split("e")
    return f"{m}e{int(e)}"


def cell_stats(spec: dict, rows: list[dict], method: str
               ) -> tuple[list, list, dict[str, np.ndarray]]:
    """Grid of (held fraction, mean steady-state max error, mean RMS) over axes 0 (x) × 1 (y);
    failed runs are left out of the error means, a cell without runs is NaN."""
    axes = spec["axes"]
    xs = axes[0]["values"]
    ys = axes[1]["values"] if len(axes) > 1 else [None]
    stats = {name: np.full((len(ys), len(xs)), np.nan) for name in ("held", "ss", "rms")}
    mine = [r for r in rows if method_of(r) == method]
    for j, y in enumerate(ys):
        for i, x in enumerate(xs):
            cell = [r for r in mine if r["params"][axes[0]["key"]] == x
                    and (y is None or r["params"][axes[1]["key"]] == y)]
            if not cell:
                continue
            stats["held"][j, i] = np.mean([r["status"] == "ok" for r in cell])
            good = [r for r in cell if not r["failed"]]
            ss = [v for r in good
                  if (v := metric(r["metrics"], ("steady_state", "max_abs_xy"))) is not None]
            rms = [v for r in good if (v := rms_xy(r["metrics"])) is not None]
            stats["ss"][j, i] = np.mean(ss) if ss else np.nan
            stats["rms"][j, i] = np.mean(rms) if rms else np.nan
    return xs, ys, stats


def empty_reason(name: str, rows: list[dict]) -> str:
    """Why panel ``name`` has no value in any cell, from the method's ``rows``: no finished
    run, or (steady state) runs shorter than the start of the steady-state window."""
    good = [r for r in rows if not r["failed"]]
    if not good:
        return "no finished run" if rows else "no run yet"
    if name == "ss":
        spans = [(metric(r["metrics"], ("duration_s",)),
                  metric(r["metrics"], ("steady_state", "from_s"))) for r in good]
        if all(d is not None and f is not None and d < f for d, f in spans):
            d_max = max(d for d, _ in spans)
            f_min = min(f for _, f in spans)
            return (f"no steady-state window:\nduration < steady_from\n"
                    f"({given(d_max)} s < {given(f_min)} s)")
    return "no value recorded"


def _empty_panel(ax, text: str) -> None:
    """A panel without data: the reason in its middle, no ticks and no colour bar."""
    ax.text(0.5, 0.5, text, ha="center", va="center", fontsize=11, color="0.25",
            transform=ax.transAxes)
    ax.set_xticks([])
    ax.set_yticks([])
    ax.set_facecolor("0.96")


def heatmap(spec: dict, rows: list[dict], method: str, path: Path) -> None:
    """Write :func:`heatmap_figure` to ``path`` (atomically)."""
    fig = heatmap_figure(spec, rows, method)
    atomic_write(path, lambda f: fig.savefig(f, format="png", dpi=90))


def heatmap_figure(spec: dict, rows: list[dict], method: str) -> Figure:
    """Three panels over the first two axes (a line plot with one axis); failed runs are
    left out of the error means, grey cells have no finished run. A panel without any value
    (e.g. the steady state of runs shorter than ``steady_from``) shows why, in place of an
    all-grey map under a meaningless colour bar."""
    from matplotlib import colormaps
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.colors import LogNorm, Normalize
    from matplotlib.figure import Figure

    axes = spec["axes"]
    xs, ys, stats = cell_stats(spec, rows, method)
    mine = [r for r in rows if method_of(r) == method]
    fig = Figure(figsize=(15, 4.6), layout="constrained")
    FigureCanvasAgg(fig)
    numeric = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in xs)
    for n, (name, title) in enumerate(PANELS):
        ax = fig.add_subplot(1, 3, n + 1)
        a = stats[name]
        ax.set_title(title)
        if not np.isfinite(a).any():
            _empty_panel(ax, empty_reason(name, mine))
            continue
        if len(axes) == 1:
            xv = xs if numeric else list(range(len(xs)))
            ax.plot(xv, a[0], "o-")
            if not numeric:
                ax.set_xticks(xv, [fmt(v) for v in xs])
            if name == "held":
                ax.set_ylim(-0.05, 1.05)
            ax.grid(alpha=0.3)
        else:
            cmap = colormaps["RdYlGn" if name == "held" else "viridis_r"].with_extremes(
                bad="0.8")
            pos = a[np.isfinite(a) & (a > 0)]
            if name == "held":
                norm = Normalize(0.0, 1.0)
            elif pos.size and pos.max() > 20 * pos.min():  # errors span decades: log colours
                norm = LogNorm(max(pos.min(), 1e-6), pos.max())
            else:
                norm = None
            im = ax.imshow(np.ma.masked_invalid(np.where(a > 0, a, np.nan) if isinstance(
                norm, LogNorm) else a), origin="lower", aspect="auto", cmap=cmap, norm=norm)
            fig.colorbar(im, ax=ax, shrink=0.85)
            ax.set_xticks(range(len(xs)), [fmt(v) for v in xs],
                          rotation=45 if len(xs) > 6 else 0)
            ax.set_yticks(range(len(ys)), [fmt(v) for v in ys])
            ax.set_ylabel(axes[1]["key"])
            if a.size <= 400:
                for (j, i), v in np.ndenumerate(a):
                    if np.isfinite(v):
                        dark = name != "held" and v > 0 and np.asarray(im.norm(v)) > 0.6
                        ax.text(i, j, f"{v:.2f}" if name == "held" else _short(v),
                                ha="center", va="center", fontsize=7,
                                color="white" if dark else "black")
        ax.set_xlabel(axes[0]["key"])
    extra = "" if len(axes) <= 2 else f", mean over {', '.join(a['key'] for a in axes[2:])}"
    fig.suptitle(f"{spec['scenario']} sweep: {method} (mean over {spec['repeats']} "
                 f"repeat(s){extra})")
    return fig
