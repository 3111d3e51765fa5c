"""The comparison figures (:func:`compare_figures`), after the paper's Sec. IV.

Fig. 2 the circle tracked by every method, Fig. 3 the disturbance estimates ``d̂`` against
``d`` (ASMDOB vs ESO), Fig. 4 ``x(t)``, ``y(t)`` and ``v(t)``, ``ω(t)``, Fig. 5 the tracking
errors, Fig. 6 error box plots; Fig. 7 (not in the paper) shows every error inside its
prescribed-performance funnel ``±ε ρ(t)``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import numpy as np

from ..trace import Trace
from .plot_common import (
    D_LABELS,
    ERR_LABELS,
    FIGSIZE,
    Array,
    finite_range,
    funnel_bound,
    method_color,
    need0,
    run0,
    save,
)


def _placeholder(path: Path, title: str, text: str) -> Path:
    fig, ax = plt.subplots(figsize=FIGSIZE)
    ax.text(0.5, 0.5, text, ha="center", va="center", transform=ax.transAxes)
    ax.set_axis_off()
    fig.suptitle(title)
    return save(fig, path)


def compare_figures(runs: dict[str, tuple[Trace, Any]], out: Path) -> list[Path]:
    """Write the comparison figures ``fig2_path.png`` … ``fig7_funnel.png`` into ``out``.

    ``runs`` maps a method label (``"PPC+ASMDOB"``, ``"SMC"``, …) to ``(trace, config)``.
    """
    out = Path(out)
    colors = {lab: method_color(lab, i) for i, lab in enumerate(runs)}
    scen = next((getattr(c, "name", "") for _, c in runs.values()), "")
    return [
        _fig2(runs, colors, scen, out / "fig2_path.png"),
        _fig3(runs, colors, scen, out / "fig3_observers.png"),
        _fig4(runs, colors, scen, out / "fig4_tracking.png"),
        _fig5(runs, colors, scen, out / "fig5_errors.png"),
        _fig6(runs, colors, scen, out / "fig6_boxplots.png"),
        _fig7(runs, colors, scen, out / "fig7_funnel.png"),
    ]


def _first_ref(runs: dict[str, tuple[Trace, Any]]) -> tuple[Array, Array] | None:
    for tr, _ in runs.values():
        p = run0(tr, "p_ref")
        if p is not None:
            return tr.t, p
    return None


def _z(runs: dict, label: str) -> float:
    """Draw order: the first method of ``runs`` on top."""
    return 2.0 + (len(runs) - list(runs).index(label)) * 0.01


def _fig2(runs, colors, scen, path: Path) -> Path:
    fig, ax = plt.subplots(figsize=FIGSIZE)
    ref = _first_ref(runs)
    if ref is not None:
        ax.plot(ref[1][:, 0], ref[1][:, 1], "k--", lw=1.4, label="reference")
    for lab, (tr, _) in runs.items():
        q = need0(tr, "q")
        ax.plot(q[:, 0], q[:, 1], color=colors[lab], lw=1.2, label=lab, zorder=_z(runs, lab))
    starts = [need0(tr, "q")[0] for tr, _ in runs.values() if len(tr.t)]
    if starts:
        ax.plot(starts[0][0], starts[0][1], "o", color="k", ms=6, label="start")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    ax.set_title(f"Fig. 2 — path tracking, {scen}", fontsize=10)
    fig.tight_layout()
    return save(fig, path)


def _fig3(runs, colors, scen, path: Path) -> Path:
    obs = {lab: tr for lab, (tr, cfg) in runs.items()
           if getattr(cfg, "observer", "none") not in (None, "", "none")
           and run0(tr, "d_hat") is not None}
    title = f"Fig. 3 — disturbance observation, {scen}"
    if not obs:
        return _placeholder(path, title, "no run with a disturbance observer")
    fig, axs = plt.subplots(3, 1, figsize=FIGSIZE, sharex=True)
    ref_lab, ref_tr = next(iter(obs.items()))
    d0 = run0(ref_tr, "d_true")
    for i, ax in enumerate(axs):
        ins = ax.inset_axes([0.56, 0.53, 0.42, 0.44])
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
            m = t <= t[0] + 1.0 if len(t) else t > 0
            ins.plot(t[m], y[m], **{k: v for k, v in kw.items() if k != "label"})
        rng = finite_range(*(y for _, y, _ in lines))
        if rng is not None:
            lo, hi = rng
            span = max(hi - lo, 1e-3)
            ax.set_ylim(lo - 0.08 * span, hi + 1.1 * span)  # headroom for the inset
        ins.text(0.02, 0.95, "first 1 s", transform=ins.transAxes, ha="left", va="top",
                 fontsize=7)
        ins.tick_params(labelsize=6)
        ins.grid(alpha=0.3)
        ax.set_ylabel(D_LABELS[i])
        ax.grid(alpha=0.3)
    axs[0].legend(loc="upper left", fontsize=7)
    axs[-1].set_xlabel("t (s)")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return save(fig, path)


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


def _fig4(runs, colors, scen, path: Path) -> Path:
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
    return save(fig, path)


def _fig5(runs, colors, scen, path: Path) -> Path:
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
    return save(fig, path)


def _fig6(runs, colors, scen, path: Path) -> Path:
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
    return save(fig, path)


def _fig7(runs, colors, scen, path: Path) -> Path:
    fig, axs = plt.subplots(3, 1, figsize=FIGSIZE, sharex=True)
    bounds = {lab: funnel_bound(tr) for lab, (tr, _) in runs.items()}
    first = next(iter(bounds.values()), None)
    shared = first is not None and all(
        b.shape == first.shape and np.allclose(b, first, equal_nan=True)
        for b in bounds.values())
    strip = 0.035  # height (axes fraction) of each method's violation strip
    for i, ax in enumerate(axs):
        lows = []
        for j, (lab, (tr, _)) in enumerate(runs.items()):
            a = np.abs(need0(tr, "e")[:, i])
            b = bounds[lab][:, i]
            ax.plot(tr.t, np.maximum(a, 1e-12), color=colors[lab], lw=0.9, label=lab,
                    zorder=_z(runs, lab))
            if not shared:
                ax.plot(tr.t, b, color=colors[lab], lw=1.0, ls="--")
            viol = a >= b
            if viol.any():
                y0 = 0.01 + j * strip
                ax.fill_between(tr.t, y0, y0 + 0.8 * strip, where=viol, step="post",
                                color=colors[lab], lw=0, transform=ax.get_xaxis_transform(),
                                zorder=5)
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
    axs[0].legend(loc="upper right", fontsize=7, ncol=3)
    axs[-1].set_xlabel("t (s)")
    note = "dashed: each method's bound ερ" if not shared else "dashed: bound ερ"
    fig.suptitle(f"Fig. 7 — |e| against the funnel, {scen}\n({note}; bottom strips: ticks "
                 "outside the funnel, one per method)", fontsize=10)
    fig.tight_layout()
    return save(fig, path)
