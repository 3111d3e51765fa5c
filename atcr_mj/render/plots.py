"""PNG figures of one run (:func:`run_figures`) and of a comparison (:func:`compare_figures`).

The comparison figures follow the paper's Sec. IV: Fig. 2 the circle tracked by every method,
Fig. 3 the disturbance estimates ``d̂`` against ``d`` (ASMDOB vs ESO), Fig. 4 ``x(t)``, ``y(t)``
and ``v(t)``, ``ω(t)``, Fig. 5 the tracking errors, Fig. 6 error box plots; Fig. 7 (not in the
paper) shows every error inside its prescribed-performance funnel ``±ε ρ(t)``.

Every figure reads run 0 of a :class:`~atcr_mj.trace.Trace` only; optional physics extras
(wheel speeds, slip, trolleys) are drawn when present and skipped when absent.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..trace import Trace  # noqa: E402

Array = np.ndarray

DPI = 110
FIGSIZE = (8.0, 6.0)
AXES = ("x", "y", "theta")
ERR_LABELS = (r"$e_x$ (m)", r"$e_y$ (m)", r"$e_\theta$ (rad)")
D_LABELS = (r"$d_{v1}$ (x)", r"$d_{v2}$ (y)", r"$d_{v3}$ ($\theta$)")
WHEELS = ("fl", "fr", "rl", "rr")
VIOLATION = "red"

# Fixed colours so a method looks the same in every comparison figure.
METHOD_COLORS = {
    "PPC+ASMDOB": "tab:blue",
    "PPC+ESO": "tab:purple",
    "PPC": "tab:cyan",
    "SMC": "tab:orange",
    "PID": "tab:green",
    "SMC+ASMDOB": "tab:brown",
    "SMC+ESO": "tab:olive",
    "PID+ASMDOB": "tab:pink",
    "PID+ESO": "tab:gray",
}
_FALLBACK = ("tab:blue", "tab:orange", "tab:green", "tab:purple", "tab:brown", "tab:pink",
             "tab:gray", "tab:olive", "tab:cyan")


def method_label(controller: str, observer: str) -> str:
    """The figure label of a method: ``"PPC+ASMDOB"``, or ``"SMC"`` without an observer."""
    c = str(controller).upper()
    return c if observer in (None, "", "none") else f"{c}+{str(observer).upper()}"


def method_color(label: str, index: int = 0) -> str:
    """The fixed colour of ``label`` (a fallback cycle for unknown labels)."""
    return METHOD_COLORS.get(label.upper(), _FALLBACK[index % len(_FALLBACK)])


# ----------------------------------------------------------------------------- helpers


def _get(trace: Trace, name: str) -> Array | None:
    """Run 0 of ``trace[name]``, or ``None`` if the trace does not have it."""
    arr = trace.data.get(name)
    if arr is None:
        return None
    arr = np.asarray(arr, dtype=float)
    return arr[:, 0] if arr.ndim >= 2 else arr


def _bound(trace: Trace) -> Array:
    """``ε ρ`` of run 0 as ``(K, 3)`` (broadcast if it was stored per axis only)."""
    b = _get(trace, "bound")
    if b is None:
        return np.full((len(trace.t), 3), np.nan)
    return np.broadcast_to(b.reshape(len(trace.t), -1), (len(trace.t), 3))


def _title(cfg: Any, what: str) -> str:
    name = getattr(cfg, "name", "run")
    ctrl = getattr(cfg, "controller", "?")
    obs = getattr(cfg, "observer", "?")
    engine = getattr(cfg, "engine", None)
    eng = f" [{engine}]" if engine else ""
    return f"{what} — {name}{eng}: {ctrl} / {obs}"


def _fault_note(trace: Trace) -> str:
    if not trace.fault:
        return ""
    when = f" at t={trace.fault_time:.3g} s" if trace.fault_time is not None else ""
    return f"\nFAULT{when}: {trace.fault}"


def _mark_fault(ax, trace: Trace) -> None:
    if trace.fault and trace.fault_time is not None:
        ax.axvline(trace.fault_time, color="k", lw=1.0, ls=":")


def _save(fig, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        fig.savefig(path, dpi=DPI)
    finally:
        plt.close(fig)
    return path


def _finite_range(*arrays: Array) -> tuple[float, float] | None:
    vals = [a[np.isfinite(a)] for a in arrays if a is not None and np.size(a)]
    vals = [v for v in vals if v.size]
    if not vals:
        return None
    allv = np.concatenate(vals)
    return float(allv.min()), float(allv.max())


def _shade_saturation(ax, t: Array, sat: Array | None, label: bool = True) -> None:
    if sat is None:
        return
    on = np.nan_to_num(sat.reshape(len(t), -1).max(axis=1)) > 0.5
    if on.any():
        ax.fill_between(t, 0, 1, where=on, step="post", color="0.8", alpha=0.6, lw=0,
                        transform=ax.get_xaxis_transform(),
                        label="saturated" if label else None)


def _placeholder(path: Path, title: str, text: str) -> Path:
    fig, ax = plt.subplots(figsize=FIGSIZE)
    ax.text(0.5, 0.5, text, ha="center", va="center", transform=ax.transAxes)
    ax.set_axis_off()
    fig.suptitle(title)
    return _save(fig, path)


# ----------------------------------------------------------------------------- one run


def run_figures(trace: Trace, cfg: Any, out: Path) -> list[Path]:
    """Write the figures of one run into ``out`` and return their paths.

    Always ``trajectory.png``, ``errors_funnel.png``, ``disturbance.png`` and ``inputs.png``;
    ``slip.png`` only when the trace has slip extras (physics runs), ``sensing.png`` when
    the controller saw an estimate (realistic sensing), ``hitch.png`` when a chain was towed.
    """
    out = Path(out)
    paths = [
        _trajectory(trace, cfg, out / "trajectory.png"),
        _errors_funnel(trace, cfg, out / "errors_funnel.png"),
        _disturbance(trace, cfg, out / "disturbance.png"),
        _inputs(trace, cfg, out / "inputs.png"),
    ]
    if any(k in trace.data for k in ("slip_long", "lateral_vel", "yaw_rate_ratio")):
        paths.append(_slip(trace, cfg, out / "slip.png"))
    cov = _get(trace, "q_est_cov")
    if cov is not None and np.nanmax(cov) > 0:
        paths.append(_sensing(trace, cfg, out / "sensing.png"))
    hf = _get(trace, "hitch_force")
    if hf is not None and np.nanmax(np.abs(hf)) > 0:
        paths.append(_hitch(trace, cfg, out / "hitch.png"))
    return paths


def _sensing(trace: Trace, cfg: Any, path: Path) -> Path:
    """Localisation error ``q̂ − q`` per axis against the estimator's own ±2σ."""
    t, dq = trace.t, _get(trace, "q_est") - _get(trace, "q")
    std = np.sqrt(np.maximum(np.diagonal(_get(trace, "q_est_cov"), axis1=1, axis2=2), 0.0))
    fig, axs = plt.subplots(3, 1, figsize=FIGSIZE, sharex=True)
    for i, (ax, name) in enumerate(zip(axs, ("x (m)", "y (m)", r"$\theta$ (rad)"),
                                       strict=True)):
        ax.fill_between(t, -2 * std[:, i], 2 * std[:, i], color="tab:blue", alpha=0.2,
                        lw=0, label=r"EKF $\pm 2\sigma$")
        ax.plot(t, dq[:, i], color="k", lw=0.8, label="estimate − truth")
        ax.set_ylabel(name)
        ax.grid(alpha=0.3)
        _mark_fault(ax, trace)
    axs[0].legend(loc="upper right", fontsize=8)
    axs[-1].set_xlabel("t (s)")
    fig.suptitle(_title(cfg, "Localisation error") + _fault_note(trace), fontsize=10)
    fig.tight_layout()
    return _save(fig, path)


def _hitch(trace: Trace, cfg: Any, path: Path) -> Path:
    t, f = trace.t, _get(trace, "hitch_force")
    fig, ax = plt.subplots(1, 1, figsize=(FIGSIZE[0], FIGSIZE[1] / 2))
    ax.plot(t, f, color="tab:brown", lw=0.9)
    ax.set(xlabel="t (s)", ylabel="hitch force (N)")
    ax.grid(alpha=0.3)
    _mark_fault(ax, trace)
    fig.suptitle(_title(cfg, "Force of the chain on the hitch") + _fault_note(trace),
                 fontsize=10)
    fig.tight_layout()
    return _save(fig, path)


def _trajectory(trace: Trace, cfg: Any, path: Path) -> Path:
    q, p_ref = _get(trace, "q"), _get(trace, "p_ref")
    fig, ax = plt.subplots(figsize=FIGSIZE)
    if p_ref is not None:
        ax.plot(p_ref[:, 0], p_ref[:, 1], "k--", lw=1.2, label="reference")
    ax.plot(q[:, 0], q[:, 1], color="tab:blue", lw=1.4, label="robot")
    if len(q):
        ax.plot(q[0, 0], q[0, 1], "o", color="tab:green", ms=7, label="start")
        ax.plot(q[-1, 0], q[-1, 1], "s", color="tab:blue", ms=6, label="end")
    troll = _get(trace, "trolley_xy")
    if troll is not None and troll.ndim == 3:
        for j in range(troll.shape[1]):
            ax.plot(troll[:, j, 0], troll[:, j, 1], color="tab:brown", lw=0.9, alpha=0.8,
                    label="trolleys" if j == 0 else None)
            ax.plot(troll[-1, j, 0], troll[-1, j, 1], "^", color="tab:brown", ms=5)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    ax.set_title(_title(cfg, "Trajectory") + _fault_note(trace), fontsize=10)
    fig.tight_layout()
    return _save(fig, path)


def _errors_funnel(trace: Trace, cfg: Any, path: Path) -> Path:
    t, e, b = trace.t, _get(trace, "e"), _bound(trace)
    fig, axs = plt.subplots(3, 2, figsize=FIGSIZE, sharex="col",
                            gridspec_kw={"width_ratios": [3, 2]})
    t_mid = t[0] + 0.5 * (t[-1] - t[0]) if len(t) else 0.0
    late = t >= t_mid
    for i in range(3):
        viol = np.abs(e[:, i]) >= b[:, i]
        for col, ax in enumerate(axs[i]):
            ax.fill_between(t, -b[:, i], b[:, i], color="tab:blue", alpha=0.15, lw=0,
                            label=r"$\pm\varepsilon\rho$ (funnel)")
            ax.plot(t, b[:, i], color="tab:blue", lw=0.6, alpha=0.6)
            ax.plot(t, -b[:, i], color="tab:blue", lw=0.6, alpha=0.6)
            ax.plot(t, e[:, i], color="k", lw=0.9, label="error")
            if viol.any():
                ax.plot(t[viol], e[viol, i], ".", color=VIOLATION, ms=2.5, label="violation")
            ax.axhline(0, color="0.5", lw=0.5)
            ax.grid(alpha=0.3)
            _mark_fault(ax, trace)
            if col == 1 and late.any():
                if t[-1] > t_mid:  # a run cut short (diverged at once) has no second half
                    ax.set_xlim(t_mid, t[-1])
                rng = _finite_range(np.abs(e[late, i]), b[late, i])
                if rng is not None and rng[1] > 0:
                    ax.set_ylim(-1.15 * rng[1], 1.15 * rng[1])
        axs[i, 0].set_ylabel(ERR_LABELS[i])
        n_v = int(viol.sum())
        axs[i, 0].text(0.99, 0.04, f"{n_v} violating ticks" if n_v else "inside the funnel",
                       transform=axs[i, 0].transAxes, ha="right", va="bottom", fontsize=7,
                       color=VIOLATION if n_v else "0.3",
                       bbox=dict(facecolor="white", edgecolor="none", alpha=0.8, pad=1))
    handles, labels = {}, {}
    for ax in axs[:, 0]:
        for h, lab in zip(*ax.get_legend_handles_labels(), strict=True):
            handles.setdefault(lab, h)
            labels.setdefault(lab, lab)
    fig.legend(list(handles.values()), list(labels), loc="upper center", ncol=3, fontsize=8,
               bbox_to_anchor=(0.5, 0.955), frameon=False)
    axs[0, 1].set_title("zoom: second half", fontsize=9)
    axs[-1, 0].set_xlabel("t (s)")
    axs[-1, 1].set_xlabel("t (s)")
    fig.suptitle(_title(cfg, "Tracking errors in the funnel") + _fault_note(trace), fontsize=10)
    fig.tight_layout(rect=(0, 0, 1, 0.93))
    return _save(fig, path)


def _disturbance(trace: Trace, cfg: Any, path: Path) -> Path:
    t, d, dh = trace.t, _get(trace, "d_true"), _get(trace, "d_hat")
    fig, axs = plt.subplots(3, 1, figsize=FIGSIZE, sharex=True)
    for i, ax in enumerate(axs):
        if d is not None:
            ax.plot(t, d[:, i], "k--", lw=1.2, label="d (true)")
        if dh is not None:
            ax.plot(t, dh[:, i], color="tab:red", lw=1.0, label=r"$\hat d$")
        ax.set_ylabel(D_LABELS[i])
        ax.grid(alpha=0.3)
        _mark_fault(ax, trace)
    axs[0].legend(loc="upper right", fontsize=8)
    axs[-1].set_xlabel("t (s)")
    fig.suptitle(_title(cfg, "Disturbance estimate") + _fault_note(trace), fontsize=10)
    fig.tight_layout()
    return _save(fig, path)


def _inputs(trace: Trace, cfg: Any, path: Path) -> Path:
    t, u, ua = trace.t, _get(trace, "u"), _get(trace, "u_applied")
    ws, wc = _get(trace, "wheel_speed"), _get(trace, "wheel_cmd")
    sat = _get(trace, "saturated")
    wheels = ws is not None or wc is not None
    fig, axs = plt.subplots(3 if wheels else 2, 1, figsize=FIGSIZE, sharex=True)
    for i, (ax, name) in enumerate(zip(axs[:2], ("v (m/s)", r"$\omega$ (rad/s)"), strict=True)):
        _shade_saturation(ax, t, sat, label=i == 0)
        if u is not None:
            ax.plot(t, u[:, i], color="tab:blue", lw=1.0, label="commanded")
        if ua is not None:
            ax.plot(t, ua[:, i], color="tab:orange", lw=1.0, ls="--", label="applied")
        ax.set_ylabel(name)
        ax.grid(alpha=0.3)
        _mark_fault(ax, trace)
    axs[0].legend(loc="upper right", fontsize=8)
    if wheels:
        ax = axs[2]
        _shade_saturation(ax, t, sat, label=False)
        for j in range(4):
            c = f"C{j}"
            w = WHEELS[j]
            if wc is not None and wc.ndim == 2 and j < wc.shape[1]:
                ax.plot(t, wc[:, j], color=c, lw=0.9, ls="--", label=f"{w} cmd")
            if ws is not None and ws.ndim == 2 and j < ws.shape[1]:
                ax.plot(t, ws[:, j], color=c, lw=0.9, label=f"{w} meas")
        ax.set_ylabel("wheel (rad/s)")
        ax.grid(alpha=0.3)
        ax.legend(loc="upper right", fontsize=7, ncol=4)
    axs[-1].set_xlabel("t (s)")
    fig.suptitle(_title(cfg, "Inputs") + _fault_note(trace), fontsize=10)
    fig.tight_layout()
    return _save(fig, path)


def _slip(trace: Trace, cfg: Any, path: Path) -> Path:
    t = trace.t
    sl, lat, yrr = (_get(trace, k) for k in ("slip_long", "lateral_vel", "yaw_rate_ratio"))
    sat = _get(trace, "saturated")
    fig, axs = plt.subplots(3, 1, figsize=FIGSIZE, sharex=True)
    rows = ((sl, "slip ratio"), (lat, "lateral vel (m/s)"), (yrr, "yaw-rate ratio"))
    for j, (ax, (arr, name)) in enumerate(zip(axs, rows, strict=True)):
        _shade_saturation(ax, t, sat, label=j == 0)
        if arr is None:
            ax.text(0.5, 0.5, "not recorded", ha="center", va="center", transform=ax.transAxes)
        elif arr.ndim == 2:
            for j in range(arr.shape[1]):
                ax.plot(t, arr[:, j], color=f"C{j}", lw=0.9,
                        label=WHEELS[j] if j < len(WHEELS) else str(j))
        else:
            ax.plot(t, arr, color="tab:blue", lw=0.9)
        ax.set_ylabel(name)
        ax.grid(alpha=0.3)
        _mark_fault(ax, trace)
    if yrr is not None:
        axs[2].axhline(1.0, color="0.4", lw=0.7, ls="--")
    for ax in axs:
        if ax.get_legend_handles_labels()[0]:
            ax.legend(loc="upper right", fontsize=7, ncol=5)
    axs[-1].set_xlabel("t (s)")
    fig.suptitle(_title(cfg, "Slip") + _fault_note(trace), fontsize=10)
    fig.tight_layout()
    return _save(fig, path)


# ----------------------------------------------------------------------------- comparison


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
        p = _get(tr, "p_ref")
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
        q = _get(tr, "q")
        ax.plot(q[:, 0], q[:, 1], color=colors[lab], lw=1.2, label=lab, zorder=_z(runs, lab))
    starts = [_get(tr, "q")[0] for tr, _ in runs.values() if len(tr.t)]
    if starts:
        ax.plot(starts[0][0], starts[0][1], "o", color="k", ms=6, label="start")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    ax.set_title(f"Fig. 2 — path tracking, {scen}", fontsize=10)
    fig.tight_layout()
    return _save(fig, path)


def _fig3(runs, colors, scen, path: Path) -> Path:
    obs = {lab: tr for lab, (tr, cfg) in runs.items()
           if getattr(cfg, "observer", "none") not in (None, "", "none")
           and _get(tr, "d_hat") is not None}
    title = f"Fig. 3 — disturbance observation, {scen}"
    if not obs:
        return _placeholder(path, title, "no run with a disturbance observer")
    fig, axs = plt.subplots(3, 1, figsize=FIGSIZE, sharex=True)
    ref_lab, ref_tr = next(iter(obs.items()))
    d0 = _get(ref_tr, "d_true")
    for i, ax in enumerate(axs):
        ins = ax.inset_axes([0.56, 0.53, 0.42, 0.44])
        lines = []
        if d0 is not None:
            lines.append((ref_tr.t, d0[:, i], dict(color="k", ls="--", lw=1.3, label="d (true)")))
        for lab, tr in obs.items():
            d = _get(tr, "d_true")
            if (d is not None and d0 is not None and lab != ref_lab
                    and (d.shape != d0.shape or not np.allclose(d, d0, equal_nan=True))):
                lines.append((tr.t, d[:, i], dict(color=colors[lab], ls=":", lw=1.0,
                                                  label=f"d ({lab})")))
            lines.append((tr.t, _get(tr, "d_hat")[:, i],
                          dict(color=colors[lab], lw=1.1, label=rf"$\hat d$ {lab}")))
        for t, y, kw in lines:
            ax.plot(t, y, **kw)
            m = t <= t[0] + 1.0 if len(t) else t > 0
            ins.plot(t[m], y[m], **{k: v for k, v in kw.items() if k != "label"})
        rng = _finite_range(*(y for _, y, _ in lines))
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
    return _save(fig, path)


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
            ax.plot(tr.t, _get(tr, "q")[:, i], color=colors[lab], lw=1.0, label=lab,
                    zorder=_z(runs, lab))
        ax.set_ylabel(name)
        ax.grid(alpha=0.3)
    for i, name in enumerate(("v (m/s)", r"$\omega$ (rad/s)")):
        ax = axs[1, i]
        ys = []
        for lab, (tr, _) in runs.items():
            u = _get(tr, "u")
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
    return _save(fig, path)


def _fig5(runs, colors, scen, path: Path) -> Path:
    fig, axs = plt.subplots(2, 1, figsize=FIGSIZE, sharex=True)
    for i, ax in enumerate(axs):
        for lab, (tr, _) in runs.items():
            ax.plot(tr.t, _get(tr, "e")[:, i], color=colors[lab], lw=1.0, label=lab,
                    zorder=_z(runs, lab))
        ax.axhline(0, color="0.5", lw=0.5)
        ax.set_ylabel(ERR_LABELS[i])
        ax.grid(alpha=0.3)
    axs[0].legend(loc="best", fontsize=8)
    axs[-1].set_xlabel("t (s)")
    fig.suptitle(f"Fig. 5 — tracking errors, {scen}", fontsize=10)
    fig.tight_layout()
    return _save(fig, path)


def _fig6(runs, colors, scen, path: Path) -> Path:
    fig, axs = plt.subplots(1, 2, figsize=FIGSIZE)
    labels = list(runs)
    pos = np.arange(1, len(labels) + 1)
    for i, ax in enumerate(axs):
        data = []
        for tr, _ in runs.values():
            a = np.abs(_get(tr, "e")[:, i])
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
    return _save(fig, path)


def _fig7(runs, colors, scen, path: Path) -> Path:
    fig, axs = plt.subplots(3, 1, figsize=FIGSIZE, sharex=True)
    bounds = {lab: _bound(tr) for lab, (tr, _) in runs.items()}
    first = next(iter(bounds.values()), None)
    shared = first is not None and all(
        b.shape == first.shape and np.allclose(b, first, equal_nan=True)
        for b in bounds.values())
    strip = 0.035  # height (axes fraction) of each method's violation strip
    for i, ax in enumerate(axs):
        lows = []
        for j, (lab, (tr, _)) in enumerate(runs.items()):
            a = np.abs(_get(tr, "e")[:, i])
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
    return _save(fig, path)
