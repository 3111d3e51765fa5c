"""The comparison figures (:func:`compare_figures`), after the paper's Sec. IV.

Fig. 2 the circle tracked by every method (a line style per method, and below it each path's
distance to the first method's, since PPC+ESO lies within millimetres of PPC+ASMDOB), Fig. 3
the disturbance estimates ``d̂`` against ``d`` (ASMDOB vs ESO; the first second zoomed in a
column of its own), Fig. 4 ``x(t)``, ``y(t)`` and ``v(t)``, ``ω(t)``, Fig. 5 the tracking
errors, Fig. 6 error box plots; Fig. 7 (not in the paper) shows every error inside its
prescribed-performance funnel ``±ε ρ(t)``, the ticks outside it in a strip under each axis.
:func:`compare_figure` builds one of them without saving it.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

from ..trace import Trace
from .plot_common import (
    D_LABELS,
    ERR_LABELS,
    FIGSIZE,
    Array,
    finite_range,
    funnel_bound,
    mark_window,
    method_color,
    need0,
    run0,
    save,
    spans,
)


def _placeholder(title: str, text: str) -> Figure:
    fig, ax = plt.subplots(figsize=FIGSIZE)
    ax.text(0.5, 0.5, text, ha="center", va="center", transform=ax.transAxes)
    ax.set_axis_off()
    fig.suptitle(title)
    return fig


def compare_figures(runs: dict[str, tuple[Trace, Any]], out: Path) -> list[Path]:
    """Write the comparison figures ``fig2_path.png`` … ``fig7_funnel.png`` into ``out``.

    ``runs`` maps a method label (``"PPC+ASMDOB"``, ``"SMC"``, …) to ``(trace, config)``.
    """
    out = Path(out)
    return [save(compare_figure(name, runs), out / f"{name}.png") for name in FIGURES]


def compare_figure(name: str, runs: dict[str, tuple[Trace, Any]]) -> Figure:
    """The comparison figure ``name`` (a key of :data:`FIGURES`, e.g. ``"fig2_path"``), not
    saved: the caller saves it (:func:`~atcr_mj.render.plot_common.save`) or closes it."""
    colors = {lab: method_color(lab, i) for i, lab in enumerate(runs)}
    scen = next((getattr(c, "name", "") for _, c in runs.values()), "")
    return FIGURES[name](runs, colors, scen)


def _first_ref(runs: dict[str, tuple[Trace, Any]]) -> tuple[Array, Array] | None:
    for tr, _ in runs.values():
        p = run0(tr, "p_ref")
        if p is not None:
            return tr.t, p
    return None


def _z(runs: dict, label: str) -> float:
    """Draw order: the first method of ``runs`` on top."""
    return 2.0 + (len(runs) - list(runs).index(label)) * 0.01


# one per method of the comparison (the fifth, dash-dot-dot, for NMPC+ASMDOB)
_LINESTYLES: tuple[Any, ...] = ("-", "--", "-.", ":", (0, (5, 1.5, 1, 1.5, 1, 1.5)))
_MARKERS = ("", "o", "s", "^", "v", "D", "P", "X", "*")


def path_style(i: int, n_ticks: int) -> dict[str, Any]:
    """The line style of the ``i``-th method's path in Fig. 2: the first one widest, solid and
    underneath, every later one thinner, dashed differently, with open markers and drawn
    above, so two paths that lie on top of each other (PPC+ESO on PPC+ASMDOB) both show."""
    step = max(n_ticks // 14, 1)
    return dict(ls=_LINESTYLES[i % len(_LINESTYLES)], lw=max(2.8 - 0.6 * i, 1.0),
                marker=_MARKERS[i % len(_MARKERS)], ms=5, mfc="none",
                markevery=(i * step // 4, step), zorder=2.0 + 0.01 * i)


def _distance_to_first(runs: dict[str, tuple[Trace, Any]]) -> list[tuple[str, Array, Array]]:
    """``(label, t, ‖p(t) − p_first(t)‖)`` of every method but the first, on the first
    method's ticks (interpolated where the time grids differ, cut to the common span)."""
    (tr0, _), *rest = runs.values()
    q0, t0 = need0(tr0, "q"), tr0.t
    out = []
    for lab, (tr, _) in list(runs.items())[1:]:
        q = need0(tr, "q")
        if not len(tr.t) or not len(t0):
            continue
        m = t0 <= tr.t[-1]
        xy = np.column_stack([np.interp(t0[m], tr.t, q[:, k]) for k in (0, 1)])
        out.append((lab, t0[m], np.hypot(*(xy - q0[m, :2]).T)))
    return out


def _length(v: float) -> str:
    """A distance for a legend: ``4.24 mm`` below 10 cm, else ``0.39 m``."""
    return f"{v * 1e3:.3g} mm" if abs(v) < 0.1 else f"{v:.2f} m"


def _fig2(runs, colors, scen) -> Figure:
    diffs = _distance_to_first(runs) if len(runs) > 1 else []
    if diffs:
        fig, (ax, dax) = plt.subplots(2, 1, figsize=(FIGSIZE[0], FIGSIZE[1] * 1.35),
                                      gridspec_kw={"height_ratios": [3, 1]})
    else:
        fig, ax = plt.subplots(figsize=FIGSIZE)
    ref = _first_ref(runs)
    if ref is not None:
        ax.plot(ref[1][:, 0], ref[1][:, 1], "k--", lw=1.0, label="reference", zorder=1.9)
    for i, (lab, (tr, _)) in enumerate(runs.items()):
        q = need0(tr, "q")
        ax.plot(q[:, 0], q[:, 1], color=colors[lab], label=lab, **path_style(i, len(q)))
    starts = [need0(tr, "q")[0] for tr, _ in runs.values() if len(tr.t)]
    if starts:
        ax.plot(starts[0][0], starts[0][1], "o", color="k", ms=6, label="start", zorder=3)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    ax.set_title(f"Fig. 2 — path tracking, {scen}", fontsize=10)
    if diffs:
        first = next(iter(runs))
        pos = []
        for i, (lab, t, d) in enumerate(diffs, start=1):
            dmax = float(np.nanmax(d)) if np.isfinite(d).any() else float("nan")
            dax.plot(t, np.where(d > 0, d, np.nan), color=colors[lab], lw=1.0,
                     ls=_LINESTYLES[i % len(_LINESTYLES)], label=f"{lab} (max {_length(dmax)})")
            pos.append(d[np.isfinite(d) & (d > 0)])
        dax.set_yscale("log")
        allpos = np.concatenate(pos) if pos else np.array([])
        if allpos.size:
            dax.set_ylim(bottom=float(np.percentile(allpos, 1)) / 2)
        dax.set_xlabel("t (s)")
        dax.set_ylabel(f"distance to\n{first} (m)")
        dax.grid(alpha=0.3)
        dax.legend(loc="lower right", fontsize=7, ncol=len(diffs))
    fig.tight_layout()
    return fig


def _fig3(runs, colors, scen) -> Figure:
    obs = {lab: tr for lab, (tr, cfg) in runs.items()
           if getattr(cfg, "observer", "none") not in (None, "", "none")
           and run0(tr, "d_hat") is not None}
    title = f"Fig. 3 — disturbance observation, {scen}"
    if not obs:
        return _placeholder(title, "no run with a disturbance observer")
    fig, axs = plt.subplots(3, 2, figsize=FIGSIZE, sharex="col",
                            gridspec_kw={"width_ratios": [3, 2]})
    ref_lab, ref_tr = next(iter(obs.items()))
    d0 = run0(ref_tr, "d_true")
    t_lo = float(ref_tr.t[0]) if len(ref_tr.t) else 0.0
    t_hi = min(t_lo + 1.0, float(ref_tr.t[-1])) if len(ref_tr.t) else 1.0
    for i, (ax, zax) in enumerate(axs):
        lines = []
        if d0 is not None:
            lines.append((ref_tr.t, d0[:, i], dict(color="k", ls="--", lw=1.3, label="d (true)")))
        for lab, tr in obs.items():
            d = run0(tr, "d_true")
            if (d is not None and d0 is not None and lab != ref_lab
                    and (d.shape != d0.shape or not np.allclose(d, d0, equal_nan=True))):
                lines.append((tr.t, d[:, i], dict(color=colors[lab], ls=":", lw=1.0,
                                                  label=f"d ({lab})")))
            lines.append((tr.t, need0(tr, "d_hat")[:, i],
                          dict(color=colors[lab], lw=1.1, label=rf"$\hat d$ {lab}")))
        for t, y, kw in lines:
            ax.plot(t, y, **kw)
            zax.plot(t, y, **kw)
        mark_window(ax, t_lo, t_hi)
        zax.set_xlim(t_lo, t_hi)
        rng = finite_range(*(y[(t >= t_lo) & (t <= t_hi)] for t, y, _ in lines))
        if rng is not None:
            pad = 0.08 * max(rng[1] - rng[0], 1e-3)
            zax.set_ylim(rng[0] - pad, rng[1] + pad)
        ax.set_ylabel(D_LABELS[i])
        for a in (ax, zax):
            a.grid(alpha=0.3)
    axs[0, 1].set_title("zoom: first 1 s (shaded on the left)", fontsize=9)
    handles, labels = axs[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="upper center", ncol=len(labels), fontsize=7,
               bbox_to_anchor=(0.5, 0.955), frameon=False)
    for a in axs[-1]:
        a.set_xlabel("t (s)")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout(rect=(0, 0, 1, 0.95))
    return fig


def _robust_ylim(ax, arrays: list[Array], q: float = 0.5) -> None:
    """Limit the y-axis to the [q, 100−q] percentiles so a start-up spike does not hide all."""
    vals = [a[np.isfinite(a)] for a in arrays if a is not None]
    vals = [v for v in vals if v.size]
    if not vals:
        return
    allv = np.concatenate(vals)
    lo, hi = np.percentile(allv, [q, 100 - q])
    full_lo, full_hi = allv.min(), allv.max()
    if hi - lo <= 0:
        return
    # only clip when the extremes are far outside the bulk of the data
    if (full_hi - full_lo) > 3.0 * (hi - lo):
        pad = 0.15 * (hi - lo)
        ax.set_ylim(lo - pad, hi + pad)
        ax.text(0.99, 0.02, "y clipped to 99% of samples", transform=ax.transAxes,
                ha="right", va="bottom", fontsize=6, color="0.4")


def _fig4(runs, colors, scen) -> Figure:
    fig, axs = plt.subplots(2, 2, figsize=FIGSIZE, sharex=True)
    ref = _first_ref(runs)
    for i, name in enumerate(("x (m)", "y (m)")):
        ax = axs[0, i]
        if ref is not None:
            ax.plot(ref[0], ref[1][:, i], "k--", lw=1.3, label="reference")
        for lab, (tr, _) in runs.items():
            ax.plot(tr.t, need0(tr, "q")[:, i], color=colors[lab], lw=1.0, label=lab,
                    zorder=_z(runs, lab))
        ax.set_ylabel(name)
        ax.grid(alpha=0.3)
    for i, name in enumerate(("v (m/s)", r"$\omega$ (rad/s)")):
        ax = axs[1, i]
        ys = []
        for lab, (tr, _) in runs.items():
            u = run0(tr, "u")
            if u is not None:
                ax.plot(tr.t, u[:, i], color=colors[lab], lw=0.9, label=lab,
                        zorder=_z(runs, lab))
                ys.append(u[:, i])
        _robust_ylim(ax, ys)
        ax.set_ylabel(name)
        ax.set_xlabel("t (s)")
        ax.grid(alpha=0.3)
    axs[0, 0].legend(loc="best", fontsize=7)
    fig.suptitle(f"Fig. 4 — tracking in x, y and commanded v, ω, {scen}", fontsize=10)
    fig.tight_layout()
    return fig


def _fig5(runs, colors, scen) -> Figure:
    fig, axs = plt.subplots(2, 1, figsize=FIGSIZE, sharex=True)
    for i, ax in enumerate(axs):
        for lab, (tr, _) in runs.items():
            ax.plot(tr.t, need0(tr, "e")[:, i], color=colors[lab], lw=1.0, label=lab,
                    zorder=_z(runs, lab))
        ax.axhline(0, color="0.5", lw=0.5)
        ax.set_ylabel(ERR_LABELS[i])
        ax.grid(alpha=0.3)
    axs[0].legend(loc="best", fontsize=8)
    axs[-1].set_xlabel("t (s)")
    fig.suptitle(f"Fig. 5 — tracking errors, {scen}", fontsize=10)
    fig.tight_layout()
    return fig


def _fig6(runs, colors, scen) -> Figure:
    fig, axs = plt.subplots(1, 2, figsize=FIGSIZE)
    labels = list(runs)
    pos = np.arange(1, len(labels) + 1)
    for i, ax in enumerate(axs):
        data = []
        for tr, _ in runs.values():
            a = np.abs(need0(tr, "e")[:, i])
            a = a[np.isfinite(a)]
            data.append(np.maximum(a, 1e-9) if a.size else np.array([np.nan]))
        bp = ax.boxplot(data, positions=pos, widths=0.6, patch_artist=True,
                        flierprops=dict(marker=".", markersize=2, alpha=0.4))
        for patch, lab in zip(bp["boxes"], labels, strict=True):
            patch.set_facecolor(colors[lab])
            patch.set_alpha(0.55)
        for med in bp["medians"]:
            med.set_color("k")
        ax.set_xticks(pos, labels, rotation=20, fontsize=8)
        ax.set_yscale("log")
        ax.set_ylabel(f"|{ERR_LABELS[i]}|  (log)")
        ax.grid(alpha=0.3, axis="y")
    fig.suptitle(f"Fig. 6 — tracking error box plots, {scen}", fontsize=10)
    fig.tight_layout()
    return fig


def _fig7(runs, colors, scen) -> Figure:
    """|e| per axis on a log scale against ``ε ρ``; under each axis a strip with one lane per
    method whose spans are the ticks outside the funnel (never drawn at a data value, where
    they would sit among the errors)."""
    n = len(runs)
    # rows: |e_x|, its strip, a spacer, |e_y|, strip, spacer, |e_θ|, strip (no gap inside a
    # pair, so a strip reads as part of the axis above it)
    fig, rows = plt.subplots(8, 1, figsize=(FIGSIZE[0], FIGSIZE[1] * 1.45), sharex=True,
                             gridspec_kw={"height_ratios": [3, 0.3 + 0.22 * n, 0.45] * 2
                                          + [3, 0.3 + 0.22 * n], "hspace": 0.0})
    for spacer in rows[2::3]:
        spacer.set_visible(False)
    axs = [a for k, a in enumerate(rows) if k % 3 != 2]
    bounds = {lab: funnel_bound(tr) for lab, (tr, _) in runs.items()}
    first = next(iter(bounds.values()), None)
    shared = first is not None and all(
        b.shape == first.shape and np.allclose(b, first, equal_nan=True)
        for b in bounds.values())
    for i in range(3):
        ax, sax = axs[2 * i], axs[2 * i + 1]
        lows, lanes = [], []
        for j, (lab, (tr, _)) in enumerate(runs.items()):
            a = np.abs(need0(tr, "e")[:, i])
            b = bounds[lab][:, i]
            ax.plot(tr.t, np.maximum(a, 1e-12), color=colors[lab], lw=0.9, label=lab,
                    zorder=_z(runs, lab))
            if not shared:
                ax.plot(tr.t, b, color=colors[lab], lw=1.0, ls="--")
            viol = a >= b
            sax.broken_barh(spans(tr.t, viol), (j - 0.35, 0.7), color=colors[lab], lw=0)
            lanes.append(f"{lab}: {int(viol.sum())}")
            fin = a[np.isfinite(a) & (a > 0)]
            if fin.size:
                lows.append(np.percentile(fin, 1))
        if shared and first is not None:
            tr0 = next(iter(runs.values()))[0]
            ax.plot(tr0.t, first[:, i], "k--", lw=1.3, label=r"$\varepsilon\rho$ (bound)",
                    zorder=4)
        ax.set_yscale("log")
        if lows:
            ax.set_ylim(bottom=max(min(lows) / 10, 1e-9))
        ax.set_ylabel(f"|{ERR_LABELS[i]}|")
        ax.grid(alpha=0.3)
        sax.set_ylim(n - 0.5, -0.5)  # the first method in the top lane
        sax.yaxis.tick_right()  # clear of the log tick labels of the axis above
        sax.set_yticks(range(n), lanes, fontsize=6)
        sax.tick_params(axis="y", length=0)
        sax.grid(alpha=0.3, axis="x")
        sax.set_facecolor("0.97")
    handles, labels = axs[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="upper center", ncol=len(labels), fontsize=7,
               bbox_to_anchor=(0.5, 0.935), frameon=False)
    axs[-1].set_xlabel("t (s)")
    fig.align_ylabels(axs)
    note = "dashed: each method's bound ερ" if not shared else "dashed: bound ερ"
    fig.suptitle(f"Fig. 7 — |e| against the funnel, {scen}\n({note}; the strip under each "
                 "axis: ticks outside the funnel, one lane per method, with their count)",
                 fontsize=10)
    fig.subplots_adjust(left=0.1, right=0.86, top=0.9, bottom=0.06)
    return fig


FIGURES: dict[str, Callable[[dict, dict, str], Figure]] = {
    "fig2_path": _fig2,
    "fig3_observers": _fig3,
    "fig4_tracking": _fig4,
    "fig5_errors": _fig5,
    "fig6_boxplots": _fig6,
    "fig7_funnel": _fig7,
}
"""The comparison figures by file stem, in the paper's order (:func:`compare_figure`)."""
