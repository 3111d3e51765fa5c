"""Markdown reports: one run (:func:`write_run_report`) and a comparison
(:func:`write_compare_report`), each a ``report.md`` that embeds its figures by relative path.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from ..trace import AXES, atomic_write

PHYSICS_KEYS = (
    "slip.longitudinal_mean",
    "slip.lateral_mean",
    "slip.yaw_rate_ratio",
    "saturation_fraction",
    "hitch_force.peak",
    "hitch_force.mean",
    "localization.rmse_xy",
    "localization.rmse_theta",
    "realtime_factor",
)


def _dotted(d: Any, key: str) -> Any:
    """``d["a"]["b"]`` for the dotted key ``"a.b"`` (or a flat ``d["a.b"]``); ``None`` if absent."""
    if isinstance(d, dict) and key in d:
        return d[key]
    cur = d
    for part in key.split("."):
        if not isinstance(cur, dict) or part not in cur:
            return None
        cur = cur[part]
    return cur


def _fmt(v: Any, unit: str = "") -> str:
    if v is None:
        return "—"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, int):
        return f"{v}{unit}"
    if isinstance(v, float):
        if not math.isfinite(v):
            return str(v)
        return f"{v:.4g}{unit}"
    return str(v)


def _label(row: dict) -> str:
    from .plots import method_label

    return method_label(row.get("controller", "?"), row.get("observer", "none"))


def _funnel_line(funnel: dict | None) -> str:
    if not funnel:
        return "funnel: —"
    held = funnel.get("held")
    first = funnel.get("first_violation_s")
    parts = [f"funnel held: **{_fmt(held)}**", f"violations: {_fmt(funnel.get('violations'))}"]
    parts.append(f"first violation: {_fmt(first, ' s') if first is not None else '—'}")
    parts.append(f"min margin: {_fmt(funnel.get('min_margin'))}")
    return " · ".join(parts)


def _figure_lines(out: Path, figures: Iterable[Path]) -> list[str]:
    lines = []
    for fig in figures:
        p = Path(fig)
        full = p if p.is_absolute() else out / p
        if not full.exists():
            continue
        try:
            rel = os.path.relpath(full, out)
        except ValueError:  # other drive (Windows)
            rel = str(full)
        rel = Path(rel).as_posix()
        lines += [f"![{p.stem}]({rel})", ""]
    return lines


def _write(path: Path, lines: list[str]) -> Path:
    text = "\n".join(lines).rstrip() + "\n"
    atomic_write(path, lambda f: f.write(text.encode()))
    return path


def write_run_report(out: Path, metrics: dict, figures: list[Path]) -> Path:
    """Write ``out/report.md`` for one run: status, metrics table, figures, video link."""
    out = Path(out)
    m = metrics
    title = m.get("scenario", "run")
    lines = [f"# {title}: {m.get('controller', '?')} / {m.get('observer', '?')}", ""]
    if m.get("engine"):
        lines += [f"Engine: `{m['engine']}` · duration {_fmt(m.get('duration_s'), ' s')} · "
                  f"{_fmt(m.get('ticks'))} ticks", ""]
    lines += [f"**Status: {m.get('status', '?')}** · {_funnel_line(m.get('funnel'))}", ""]
    fault = m.get("fault")
    if fault:
        if isinstance(fault, dict):
            desc = f"{fault.get('message', '?')} at t = {_fmt(fault.get('time_s'), ' s')}"
            if fault.get("last_state") is not None:
                desc += f"; last state {fault['last_state']}"
        else:
            desc = str(fault)
        lines += [f"> **Fault:** {desc}", ""]

    lines += ["## Metrics", "", "| metric | x | y | theta |", "|---|---|---|---|"]
    for stat in ("rms", "max", "mean"):
        vals = [_fmt(_dotted(m, f"error.{ax}.{stat}")) for ax in AXES]
        lines.append(f"| error {stat} | " + " | ".join(vals) + " |")
    vals = [_fmt(_dotted(m, f"estimation.rmse.{ax}")) for ax in AXES]
    lines.append("| estimation RMSE | " + " | ".join(vals) + " |")
    lines.append("")
    lines += ["| metric | value |", "|---|---|"]
    ss = m.get("steady_state") or {}
    lines.append(f"| steady-state max abs xy (t ≥ {_fmt(ss.get('from_s'), ' s')}) | "
                 f"{_fmt(ss.get('max_abs_xy'))} |")
    if ss.get("rms_xy") is not None:
        lines.append(f"| steady-state rms xy | {_fmt(ss.get('rms_xy'))} |")
    est = m.get("estimation") or {}
    settle = est.get("settle_s")
    lines.append(f"| estimation settle time (tol {_fmt(est.get('settle_tol'))}) | "
                 f"{_fmt(settle, ' s') if settle is not None else 'never'} |")
    for key in PHYSICS_KEYS:
        v = _dotted(m, key)
        if v is not None:
            lines.append(f"| {key} | {_fmt(v)} |")
    if m.get("wall_time_s") is not None:
        lines.append(f"| wall_time_s | {_fmt(m['wall_time_s'])} |")
    lines.append("")

    if (out / "video.mp4").exists():
        lines += ["## Video", "", "[video.mp4](video.mp4)", ""]
    figs = _figure_lines(out, figures)
    if figs:
        lines += ["## Figures", ""] + figs
    return _write(out / "report.md", lines)


def write_compare_report(out: Path, table_md: str, rows: list[dict],
                         figures: list[Path]) -> Path:
    """Write ``out/report.md`` for a comparison: the table, a line per method, the figures."""
    out = Path(out)
    scen = next((r.get("scenario") for r in rows if r.get("scenario")), None)
    lines = [f"# Comparison{': ' + scen if scen else ''}", ""]
    if table_md.strip():
        lines += [table_md.strip(), ""]
    if rows:
        lines += ["## Methods", ""]
    for r in rows:
        line = f"- **{_label(r)}** — status **{r.get('status', '?')}** · "
        line += _funnel_line(r.get("funnel"))
        if r.get("observer", "none") not in (None, "", "none"):
            rm = [_fmt(_dotted(r, f"estimation.rmse.{ax}")) for ax in AXES]
            settle = _dotted(r, "estimation.settle_s")
            line += (f" · observer RMSE x/y/θ: {' / '.join(rm)}"
                     f" (settles {_fmt(settle, ' s') if settle is not None else 'never'})")
        ex, ey = _dotted(r, "error.x.rms"), _dotted(r, "error.y.rms")
        if ex is not None or ey is not None:
            line += f" · error RMS x/y: {_fmt(ex)} / {_fmt(ey)}"
        if r.get("fault"):
            f = r["fault"]
            line += f" · fault: {f.get('message', f) if isinstance(f, dict) else f}"
        lines.append(line)
    lines.append("")
    figs = _figure_lines(out, figures)
    if figs:
        lines += ["## Figures", ""] + figs
    return _write(out / "report.md", lines)
