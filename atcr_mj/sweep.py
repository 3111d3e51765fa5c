"""``atcr-mj sweep``: parameter sweeps on batched physics, resumable, optionally on Ray.

>>> from atcr_mj.sweep import sweep
>>> rows = sweep("tow_circle", {"floor.mu": [0.3, 0.8], "trolleys": [0, 3]},
...              [("ppc", "asmdob"), ("pid", "none")], fixed={"duration": "5"},
...              out=Path("renders/tow_circle/sweep"))          # doctest: +SKIP

A *row* is one run: the scenario, the ``fixed`` overrides, one value per grid axis, one
``(controller, observer)`` method and one seed (``seed + repeat``). Its id is a stable hash
of those resolved overrides (:func:`row_id`).

Resume protocol (``OUT`` is the output folder):

1. Every row config is built and validated before anything is written (bad input raises
   :class:`ConfigError`; the CLI prints one line and exits 2).
2. ``OUT/spec.json`` holds the sweep's spec (scenario, engine, axes, methods, repeats, seed,
   fixed overrides, and a hash of the resolved base config, so that a changed scenario
   definition is not mixed with old rows either). If it exists and differs, the sweep is
   refused (field ``--out``); if absent it is written atomically before the first run.
   ``OUT/.lock`` (``flock``) keeps a second sweep from writing into the same folder.
3. ``OUT/rows.jsonl`` is the only source of truth: one JSON row per line, appended with
   ``flush`` + ``fsync`` as soon as the chunk that computed it finishes. Reading it ignores a
   torn last line (a kill mid-write: the partial line is cut off before appending again),
   and deduplicates by row id (first wins). Rows whose id is present are not run again.
4. The remaining rows are grouped by :func:`atcr_mj.run.batch_key` and split into chunks
   (``chunk`` rows at most); each chunk is one :func:`atcr_mj.run.simulate_many` call (rows
   of kinematic scenarios run one at a time), locally or as a Ray task.
5. After every chunk and at the end, ``sweep.csv``, ``sweep.json`` and ``envelope.md`` are
   regenerated from the rows (atomic writes); the ``heatmap_<controller>-<observer>.png``
   figures too, but at most every ``FIGURE_INTERVAL_S`` (they cost ~0.6 s each) and at the
   end. A killed sweep loses at most the chunks that were running.

A row whose run diverged (status ``diverged``), or whose chunk raised (status ``error``),
is recorded with ``failed = true`` and its fault message; the sweep goes on.
"""

from __future__ import annotations

import argparse
import copy
import csv
import hashlib
import importlib.util
import io
import itertools
import json
import math
import os
import sys
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from . import scenarios
from .config import ScenarioConfig, apply_override, coerce, leaves, parse_set, to_dict, validate
from .errors import ConfigError
from .trace import atomic_write, check_out_dir

RENDERS = Path("renders")
FIGURE_INTERVAL_S = 20.0  # heatmaps (~0.6 s each) re-rendered at most this often, and at the end
# Keys a grid axis or --set may not name: each row sets them itself.
RESERVED = {"controller": "--controller/--method", "observer": "--observer/--method",
            "seed": "--seed/--repeats"}
CSV_METRICS: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("funnel_held", ("funnel", "held")),
    ("violations", ("funnel", "violations")),
    ("first_violation_s", ("funnel", "first_violation_s")),
    ("min_margin", ("funnel", "min_margin")),
    ("ss_max_abs_xy", ("steady_state", "max_abs_xy")),
    ("rms_x", ("error", "x", "rms")),
    ("rms_y", ("error", "y", "rms")),
    ("mean_x", ("error", "x", "mean")),
    ("mean_y", ("error", "y", "mean")),
    ("est_rmse_x", ("estimation", "rmse", "x")),
    ("est_rmse_y", ("estimation", "rmse", "y")),
    ("est_rmse_theta", ("estimation", "rmse", "theta")),
    ("yaw_rate_ratio", ("slip", "yaw_rate_ratio")),
    ("saturation_fraction", ("saturation_fraction",)),
)


# ----------------------------------------------------------------------------- grid parsing


def _key_types(cfg: ScenarioConfig | None = None) -> dict[str, Any]:
    return {k: tp for k, tp, _, _ in leaves(cfg if cfg is not None else ScenarioConfig())}


def _check_key(key: str, types: dict[str, Any]) -> Any:
    """The annotation of ``key``; unknown keys get apply_override's nearest-key hint."""
    if key in RESERVED:
        raise ConfigError(key, f"is set per row; use {RESERVED[key]}")
    if key not in types:  # apply_override raises the unknown-key error with its hint
        apply_override(ScenarioConfig(), key, "")
        raise ConfigError(key, "unknown key; see --help-config")
    return types[key]


def _text(v: Any) -> str:
    """The ``--set`` text of a typed value (floats round-trip exactly through ``repr``)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (list, tuple)):
        return json.dumps(list(v))
    return str(v)


def _plain(v: Any) -> Any:
    """A coerced value as plain JSON (tuples become lists)."""
    if isinstance(v, tuple):
        return [_plain(x) for x in v]
    if isinstance(v, list):
        return [_plain(x) for x in v]
    return v


def _normalise(key: str, tp: Any, values: Iterable[Any]) -> list:
    out = []
    for v in values:
        out.append(_plain(coerce(key, tp, v if isinstance(v, str) else _text(v))))
    if not out:
        raise ConfigError(key, "a grid axis needs at least one value")
    seen = [json.dumps(v) for v in out]
    if len(set(seen)) != len(seen):
        raise ConfigError(key, f"duplicate values in the grid axis: {out}")
    return out


def parse_grid(text: str, cfg: ScenarioConfig | None = None) -> tuple[str, list]:
    """``KEY=a:b:n`` (n values, linspace inclusive) or ``KEY=v1,v2,...`` → ``(key, values)``.

    Values are coerced by the key's type (``trolleys`` gives ints); sequence keys take a JSON
    list of values (``funnel.rho_inf=[[...],[...]]``). Raises :class:`ConfigError` naming
    the key (or ``--grid`` when there is no ``=``).
    """
    if "=" not in text:
        raise ConfigError("--grid", f"expected KEY=a:b:n or KEY=v1,v2,..., got {text!r}")
    key, spec = (s.strip() for s in text.split("=", 1))
    tp = _check_key(key, _key_types(cfg))
    if not spec:
        raise ConfigError(key, "a grid axis needs at least one value")
    if tp in (int, float) and ":" in spec:
        parts = spec.split(":")
        if len(parts) != 3:
            raise ConfigError(key, f"expected a range a:b:n, got {spec!r}")
        try:
            a, b = float(parts[0]), float(parts[1])
        except ValueError:
            raise ConfigError(key, f"range ends must be numbers, got {spec!r}") from None
        try:
            n = int(parts[2])
        except ValueError:
            raise ConfigError(key, f"range count n must be an integer, got {parts[2]!r}") from None
        if n < 1:
            raise ConfigError(key, f"range a:b:n needs n >= 1, got {n}")
        if not (math.isfinite(a) and math.isfinite(b)):
            raise ConfigError(key, f"range ends must be finite, got {spec!r}")
        vals = np.linspace(a, b, n)
        if tp is int:
            if not np.allclose(vals, np.round(vals), atol=1e-9):
                raise ConfigError(key, f"integer key: range {spec!r} gives non-integer values")
            return key, _normalise(key, tp, [int(round(v)) for v in vals])
        return key, _normalise(key, tp, [round(float(v), 12) for v in vals])
    if spec.startswith("[") and tp not in (int, float, bool, str):
        try:
            items = json.loads(spec)
        except json.JSONDecodeError:
            raise ConfigError(key, f"expected a JSON list of values, got {spec!r}") from None
        if not isinstance(items, list):
            raise ConfigError(key, f"expected a JSON list of values, got {spec!r}")
        return key, _normalise(key, tp, items)
    items = [s.strip() for s in spec.split(",")]
    if any(not s for s in items):
        raise ConfigError(key, f"empty value in the list {spec!r}")
    return key, _normalise(key, tp, items)


def parse_methods(methods: str | None, controllers: str | None,
                  observers: str | None) -> list[tuple[str, str]]:
    """``--method c+o,...`` or the cross product of ``--controller`` and ``--observer``."""
    if methods:
        if controllers or observers:
            raise ConfigError("--method", "give either --method or --controller/--observer")
        out = []
        for m in methods.split(","):
            c, sep, o = m.strip().partition("+")
            if not sep or not c or not o:
                raise ConfigError("--method", f"expected CONTROLLER+OBSERVER, got {m!r}")
            out.append((c, o))
    else:
        cs = [s.strip() for s in (controllers or "ppc").split(",")]
        os_ = [s.strip() for s in (observers or "asmdob").split(",")]
        out = list(itertools.product(cs, os_))
    if len(set(out)) != len(out):
        raise ConfigError("--method", f"duplicate methods: {out}")
    return out


# ----------------------------------------------------------------------------- rows


@dataclass
class Row:
    """One run of the sweep: its overrides and its validated config."""

    index: int
    id: str
    params: dict[str, Any]
    controller: str
    observer: str
    repeat: int
    seed: int
    cfg: ScenarioConfig


def row_id(params: dict[str, Any], controller: str, observer: str, seed: int) -> str:
    """Stable hash of a row's resolved overrides (axis values, method, seed)."""
    text = json.dumps({"params": params, "controller": controller, "observer": observer,
                       "seed": seed}, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def expand(scenario: str, grid: dict[str, list], methods: list[tuple[str, str]],
           repeats: int = 1, seed: int = 0, fixed: dict[str, str] | None = None,
           engine: str | None = None) -> tuple[dict, list[Row]]:
    """The spec and the validated rows of a sweep (raises ConfigError, runs nothing)."""
    base = scenarios.get(scenario)
    scenarios.with_engine(base, engine)
    types = _key_types(base)
    fixed = {k: v if isinstance(v, str) else _text(v) for k, v in (fixed or {}).items()}
    for k, v in fixed.items():
        _check_key(k, types)
        if k in grid:
            raise ConfigError(k, "is both a --set override and a --grid axis")
        apply_override(base, k, v)
    axes = {k: _normalise(k, _check_key(k, types), vals) for k, vals in grid.items()}
    if not isinstance(repeats, int) or repeats < 1:
        raise ConfigError("--repeats", f"must be an integer >= 1, got {repeats}")
    if not methods:
        raise ConfigError("--method", "needs at least one controller+observer")
    rows: list[Row] = []
    for c, o in methods:
        for combo in itertools.product(*axes.values()):
            params = dict(zip(axes, combo, strict=True))
            for r in range(repeats):
                cfg = copy.deepcopy(base)
                for k, v in params.items():
                    apply_override(cfg, k, _text(v))
                cfg.controller, cfg.observer, cfg.seed = c, o, seed + r
                validate(cfg)  # covers trolleys, friction, patches and trolley mass too
                rid = row_id(params, c, o, seed + r)
                rows.append(Row(len(rows), rid, params, c, o, r, seed + r, cfg))
    base_text = json.dumps(to_dict(base), sort_keys=True)  # catches edited scenario code
    spec = {"scenario": scenario, "engine": engine,
            "axes": [{"key": k, "values": v} for k, v in axes.items()],
            "methods": [list(m) for m in methods], "repeats": repeats, "seed": seed,
            "fixed": {k: _plain(coerce(k, types[k], v)) for k, v in fixed.items()},
            "base_config_sha256": hashlib.sha256(base_text.encode()).hexdigest()[:16]}
    return spec, rows


# ----------------------------------------------------------------------------- running


def _clean(obj: Any) -> Any:
    """JSON-safe copy: numpy scalars to Python, non-finite floats to ``None``."""
    if isinstance(obj, dict):
        return {k: _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    if isinstance(obj, (np.floating, np.integer, np.bool_)):
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def run_chunk(cfgs: list[ScenarioConfig], nthread: int = 1) -> list[dict]:
    """Metrics (without config) of each config: one ``simulate_many`` call for physics,
    ``simulate`` one by one for kinematic configs. The same code runs in Ray workers.

    If the chunk raises, its rows run one by one so that only the faulty one is lost; a
    single row that raises becomes ``status = "error"`` with the exception as its fault.
    """
    from .run import evaluate, simulate, simulate_many

    t0 = time.perf_counter()
    try:
        if cfgs[0].engine == "kinematic":
            results = []
            for c in cfgs:
                t = time.perf_counter()
                trace = simulate(c)
                results.append((trace, time.perf_counter() - t))
        else:
            results = simulate_many(cfgs, nthread=nthread)
        out = []
        for c, (trace, wall) in zip(cfgs, results, strict=True):
            m = evaluate(c, trace, wall)
            m.pop("config", None)
            out.append(_clean(m))
        return out
    except Exception as exc:
        if len(cfgs) > 1:
            return [run_chunk([c], nthread)[0] for c in cfgs]
        c = cfgs[0]
        return [{"scenario": c.name, "engine": c.engine, "controller": c.controller,
                 "observer": c.observer, "status": "error",
                 "fault": {"message": f"{type(exc).__name__}: {exc}"},
                 "wall_time_s": time.perf_counter() - t0}]


def _record(row: Row, m: dict) -> dict:
    fault = (m.get("fault") or {}).get("message")
    return {"id": row.id, "index": row.index, "params": row.params,
            "controller": row.controller, "observer": row.observer, "repeat": row.repeat,
            "seed": row.seed, "status": m["status"],
            "failed": m["status"] in ("diverged", "error"), "fault": fault,
            "wall_time_s": m.get("wall_time_s"), "metrics": m}


def make_chunks(rows: list[Row], chunk: int) -> list[list[Row]]:
    """Rows grouped by batch key (first-appearance order), split into ``chunk`` rows at most
    (``0`` = whole groups; kinematic rows default to one per chunk)."""
    from .run import batch_key

    groups: dict[str, list[Row]] = {}
    for r in rows:
        groups.setdefault(batch_key(r.cfg), []).append(r)
    out = []
    for g in groups.values():
        size = chunk or (1 if g[0].cfg.engine == "kinematic" else len(g))
        out += [g[i:i + size] for i in range(0, len(g), size)]
    return out


# ----------------------------------------------------------------------------- rows.jsonl


def read_rows(path: Path) -> dict[str, dict]:
    """Rows of ``rows.jsonl`` by id: torn or malformed lines are skipped, first id wins."""
    rows: dict[str, dict] = {}
    if not path.exists():
        return rows
    for line in path.read_bytes().split(b"\n"):
        try:
            r = json.loads(line)
        except (json.JSONDecodeError, UnicodeDecodeError):
            continue
        if isinstance(r, dict) and isinstance(r.get("id"), str):
            rows.setdefault(r["id"], r)
    return rows


def _repair_tail(path: Path) -> None:
    """Cut a torn last line (no trailing newline) so the next append starts a fresh line."""
    if not path.exists():
        return
    data = path.read_bytes()
    if data and not data.endswith(b"\n"):
        with open(path, "r+b") as f:
            f.truncate(data.rfind(b"\n") + 1)
            f.flush()
            os.fsync(f.fileno())


def append_rows(path: Path, rows: list[dict]) -> None:
    """Append rows as JSON lines, then ``flush`` and ``fsync`` (durable before returning)."""
    text = "".join(json.dumps(r, allow_nan=False) + "\n" for r in rows)
    with open(path, "ab") as f:
        f.write(text.encode())
        f.flush()
        os.fsync(f.fileno())


class _Lock:
    """An exclusive ``flock`` on ``OUT/.lock`` (released by the OS if the process dies)."""

    def __init__(self, path: Path) -> None:
        self.path, self.f = path, None

    def __enter__(self) -> _Lock:
        try:
            import fcntl
        except ImportError:  # not POSIX: no locking
            return self
        self.f = open(self.path, "w")  # noqa: SIM115
        try:
            fcntl.flock(self.f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            self.f.close()
            raise ConfigError("--out", f"another sweep is writing to {self.path.parent}") from None
        return self

    def __exit__(self, *exc: object) -> None:
        if self.f is not None:
            self.f.close()


# ----------------------------------------------------------------------------- outputs


def _get(m: dict, path: tuple[str, ...]) -> Any:
    for p in path:
        if not isinstance(m, dict):
            return None
        m = m.get(p)  # type: ignore[assignment]
    return m


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:g}"
    return json.dumps(v) if isinstance(v, list) else str(v)


def _short(v: float) -> str:
    """At most ~5 characters: ``12``, ``0.34``, ``9.1e-4``."""
    if v == 0 or 0.01 <= abs(v) < 100:
        return f"{v:.2g}"
    m, e = f"{v:.1e}".split("e")
    return f"{m}e{int(e)}"


def _method(r: dict) -> str:
    return f"{r['controller']}+{r['observer']}"


def _rms_xy(m: dict) -> float | None:
    x, y = _get(m, ("error", "x", "rms")), _get(m, ("error", "y", "rms"))
    return None if x is None or y is None else math.hypot(x, y)


def csv_text(spec: dict, rows: list[dict]) -> str:
    keys = [a["key"] for a in spec["axes"]]
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["id", "index", *keys, "controller", "observer", "repeat", "seed", "status",
                "failed", *(c for c, _ in CSV_METRICS), "fault", "wall_time_s"])
    for r in rows:
        m = r["metrics"]
        vals = [_get(m, p) for _, p in CSV_METRICS]
        w.writerow([r["id"], r["index"], *(_text(r["params"][k]) for k in keys),
                    r["controller"], r["observer"], r["repeat"], r["seed"], r["status"],
                    r["failed"], *("" if v is None else v for v in vals), r["fault"] or "",
                    r["wall_time_s"]])
    return buf.getvalue()


def _ranges(values: list, ok: list[bool]) -> list[list]:
    """Contiguous runs of ``ok`` along ``values`` as ``[first, last]`` pairs."""
    out, start = [], None
    for i, good in enumerate([*ok, False]):
        if good and start is None:
            start = i
        elif not good and start is not None:
            out.append([values[start], values[i - 1]])
            start = None
    return out


def envelope(spec: dict, rows: list[dict]) -> list[dict]:
    """Per method: held/done/total and, for each value of the second axis (or once), the
    ranges of the first axis where every run of the cell (repeats, other axes) ended ``ok``.
    A cell with a missing row does not count as held."""
    axes = spec["axes"]
    n_cell = spec["repeats"] * math.prod(len(a["values"]) for a in axes[2:])
    out = []
    for c, o in spec["methods"]:
        mine = [r for r in rows if r["controller"] == c and r["observer"] == o]
        total = spec["repeats"] * math.prod(len(a["values"]) for a in axes)
        ent: dict[str, Any] = {"method": f"{c}+{o}", "held": sum(r["status"] == "ok"
                                                                 for r in mine),
                               "failed": sum(bool(r["failed"]) for r in mine),
                               "done": len(mine), "total": total, "by": []}
        if axes:
            k1, v1 = axes[0]["key"], axes[0]["values"]
            k2, v2s = (axes[1]["key"], axes[1]["values"]) if len(axes) > 1 else (None, [None])
            for v2 in v2s:
                ok = []
                for v1_ in v1:
                    cell = [r for r in mine if r["params"][k1] == v1_
                            and (k2 is None or r["params"][k2] == v2)]
                    ok.append(len(cell) == n_cell and all(r["status"] == "ok" for r in cell))
                ent["by"].append({"value": v2, "held_ranges": _ranges(v1, ok)})
        out.append(ent)
    return out


def envelope_md(spec: dict, env: list[dict], n_done: int, n_total: int) -> str:
    axes = spec["axes"]
    desc = ", ".join(f"{a['key']} ({len(a['values'])}: {', '.join(map(_fmt, a['values']))})"
                     for a in axes) or "no grid axes"
    lines = [f"# Sweep envelope: {spec['scenario']}", "",
             f"Axes: {desc}; {spec['repeats']} repeat(s) from seed {spec['seed']}; "
             f"{n_done}/{n_total} runs done.", "",
             "A cell *held* when every run in it (all repeats"
             + (", all values of the other axes" if len(axes) > 2 else "")
             + ") ended with status `ok`: no funnel violation and no fault.", ""]
    for e in env:
        lines += [f"## {e['method']}: held {e['held']}/{e['total']} "
                  f"({e['failed']} failed, {e['done']} done)", ""]
        if not axes:
            continue
        k1 = axes[0]["key"]
        k2 = axes[1]["key"] if len(axes) > 1 else None
        lines += [f"| {k2} | {k1} where all runs held |" if k2 else f"| {k1} where all runs held |",
                  "|---|---|" if k2 else "|---|"]
        for b in e["by"]:
            rng = ", ".join(_fmt(a) if a == z else f"{_fmt(a)} – {_fmt(z)}"
                            for a, z in b["held_ranges"]) or "none"
            lines.append(f"| {_fmt(b['value'])} | {rng} |" if k2 else f"| {rng} |")
        lines.append("")
    return "\n".join(lines)


def _cell_stats(spec: dict, rows: list[dict], method: str) -> tuple[list, list, dict]:
    """Grid of (held fraction, mean steady-state max error, mean RMS) over axes 0 (x) × 1 (y)."""
    axes = spec["axes"]
    xs = axes[0]["values"]
    ys = axes[1]["values"] if len(axes) > 1 else [None]
    stats = {name: np.full((len(ys), len(xs)), np.nan) for name in ("held", "ss", "rms")}
    mine = [r for r in rows if _method(r) == method]
    for j, y in enumerate(ys):
        for i, x in enumerate(xs):
            cell = [r for r in mine if r["params"][axes[0]["key"]] == x
                    and (y is None or r["params"][axes[1]["key"]] == y)]
            if not cell:
                continue
            stats["held"][j, i] = np.mean([r["status"] == "ok" for r in cell])
            good = [r for r in cell if not r["failed"]]
            ss = [v for r in good if (v := _get(r["metrics"], ("steady_state", "max_abs_xy")))
                  is not None]
            rms = [v for r in good if (v := _rms_xy(r["metrics"])) is not None]
            stats["ss"][j, i] = np.mean(ss) if ss else np.nan
            stats["rms"][j, i] = np.mean(rms) if rms else np.nan
    return xs, ys, stats


PANELS = (("held", "funnel held (fraction)"), ("ss", "steady-state max |e_xy| (m)"),
          ("rms", "RMS |e_xy| (m), whole run"))


def heatmap(spec: dict, rows: list[dict], method: str, path: Path) -> None:
    """Three panels over the first two axes (a line plot with one axis); failed runs are
    left out of the error means, grey cells have no finished run."""
    from matplotlib import colormaps
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.colors import LogNorm, Normalize
    from matplotlib.figure import Figure

    axes = spec["axes"]
    xs, ys, stats = _cell_stats(spec, rows, method)
    fig = Figure(figsize=(15, 4.6), layout="constrained")
    FigureCanvasAgg(fig)
    numeric = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in xs)
    for n, (name, title) in enumerate(PANELS):
        ax = fig.add_subplot(1, 3, n + 1)
        a = stats[name]
        if len(axes) == 1:
            xv = xs if numeric else list(range(len(xs)))
            ax.plot(xv, a[0], "o-")
            if not numeric:
                ax.set_xticks(xv, [_fmt(v) for v in xs])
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
            ax.set_xticks(range(len(xs)), [_fmt(v) for v in xs],
                          rotation=45 if len(xs) > 6 else 0)
            ax.set_yticks(range(len(ys)), [_fmt(v) for v in ys])
            ax.set_ylabel(axes[1]["key"])
            if a.size <= 400:
                for (j, i), v in np.ndenumerate(a):
                    if np.isfinite(v):
                        dark = name != "held" and v > 0 and im.norm(v) > 0.6
                        ax.text(i, j, f"{v:.2f}" if name == "held" else _short(v),
                                ha="center", va="center", fontsize=7,
                                color="white" if dark else "black")
        ax.set_xlabel(axes[0]["key"])
        ax.set_title(title)
    extra = "" if len(axes) <= 2 else f", mean over {', '.join(a['key'] for a in axes[2:])}"
    fig.suptitle(f"{spec['scenario']} sweep: {method} (mean over {spec['repeats']} "
                 f"repeat(s){extra})")
    atomic_write(path, lambda f: fig.savefig(f, format="png", dpi=90))


def write_outputs(out: Path, spec: dict, rows: list[dict], n_total: int,
                  figures: bool = True) -> None:
    """Regenerate sweep.csv, sweep.json, envelope.md and (``figures``) the heatmaps."""
    from .run import write_json

    rows = sorted(rows, key=lambda r: r["index"])
    atomic_write(out / "sweep.csv", lambda f: f.write(csv_text(spec, rows).encode()))
    env = envelope(spec, rows)
    write_json(out / "sweep.json", {**spec, "n_rows": n_total, "n_done": len(rows),
                                    "complete": len(rows) == n_total, "envelope": env,
                                    "rows": rows})
    md = envelope_md(spec, env, len(rows), n_total)
    atomic_write(out / "envelope.md", lambda f: f.write(md.encode()))
    if figures and spec["axes"]:
        for c, o in spec["methods"]:
            heatmap(spec, rows, f"{c}+{o}", out / f"heatmap_{c}-{o}.png")


# ----------------------------------------------------------------------------- API


def _check_spec(out: Path, spec: dict) -> None:
    """Refuse (field ``--out``) a folder holding another sweep's rows."""
    spec_path = out / "spec.json"
    if spec_path.exists():
        try:
            old = json.loads(spec_path.read_text())
        except json.JSONDecodeError:
            old = None
        if json.dumps(old, sort_keys=True) != json.dumps(spec, sort_keys=True):
            raise ConfigError("--out", f"{out} holds a different sweep (see its spec.json); "
                              "use another --out or delete the folder")
    elif (out / "rows.jsonl").exists():
        raise ConfigError("--out", f"{out} has rows.jsonl but no spec.json; use another --out")


def _ray_available() -> bool:
    return importlib.util.find_spec("ray") is not None


def sweep(scenario: str, grid: dict[str, list], methods: list[tuple[str, str]],
          repeats: int = 1, seed: int = 0, fixed: dict[str, str] | None = None,
          out: Path | str | None = None, backend: str = "batch", workers: int | None = None,
          address: str | None = None, nthread: int | None = None, progress: bool = False,
          chunk: int = 0, engine: str | None = None,
          on_chunk: Callable[[list[dict]], None] | None = None) -> list[dict]:
    """Run (or resume) a sweep into ``out`` and return all its rows in row order.

    ``grid`` maps config keys to values, ``methods`` lists ``(controller, observer)``,
    ``repeats`` runs each point with seeds ``seed, seed + 1, …``, ``fixed`` are ``--set``
    overrides of every run. ``backend`` is ``"batch"`` (this process, ``nthread`` MuJoCo
    threads, default one per CPU) or ``"ray"`` (``workers`` local CPUs, or the cluster at
    ``address``). ``chunk`` caps the rows of one simulate_many call (0 = a whole batch group;
    Ray: enough chunks for 2 per worker). See the module docstring for the resume protocol.
    """
    if backend not in ("batch", "ray"):
        raise ConfigError("--backend", f"unknown backend {backend!r}; allowed: batch, ray")
    if backend == "ray" and not _ray_available():
        raise ConfigError("--backend", "ray is not installed; install the extra: "
                          "pip install 'atcr-mj[ray]'")
    if workers is not None and workers < 1:
        raise ConfigError("--workers", f"must be >= 1, got {workers}")
    if chunk < 0:
        raise ConfigError("--chunk", f"must be >= 0, got {chunk}")
    spec, rows = expand(scenario, grid, methods, repeats, seed, fixed, engine)
    out = Path(out) if out is not None else RENDERS / scenario / "sweep"
    check_out_dir(out)
    if nthread is not None and nthread < 0:
        raise ConfigError("--nthread", f"must be >= 0 (0 = all threads), got {nthread}")
    _check_spec(out, spec)  # before anything is written
    n_workers = workers or os.cpu_count() or 1
    # nthread=0 is a different mujoco.batch path: measured to drift from run.run() (single
    # MjData) on chaotic rows, where nthread >= 1 matches it to the bit.
    nthread = nthread if nthread is not None else os.cpu_count() or 1
    ray_started = False
    have = read_rows(out / "rows.jsonl")
    if backend == "ray" and any(r.id not in have for r in rows):
        from . import sweep_ray

        ray_started = sweep_ray.connect(n_workers, address)  # a bad --address writes nothing
    try:
        return _run(out, spec, rows, backend, n_workers, nthread, progress, chunk, on_chunk)
    finally:
        if ray_started:
            sweep_ray.shutdown()


def _run(out: Path, spec: dict, rows: list[Row], backend: str, n_workers: int, nthread: int,
         progress: bool, chunk: int, on_chunk: Callable[[list[dict]], None] | None
         ) -> list[dict]:
    """The resume loop of :func:`sweep` (steps 2-5 of the module docstring)."""
    spec_path, rows_path = out / "spec.json", out / "rows.jsonl"
    out.mkdir(parents=True, exist_ok=True)
    with _Lock(out / ".lock"):
        _check_spec(out, spec)  # again, now that no other sweep can write here
        if not spec_path.exists():
            atomic_write(spec_path, lambda f: f.write(json.dumps(spec, indent=2).encode()))
        _repair_tail(rows_path)
        ids = {r.id for r in rows}
        done = {k: v for k, v in read_rows(rows_path).items()
                if k in ids and v.get("status") != "error"}  # a raised chunk is retried
        todo = [r for r in rows if r.id not in done]
        last_fig, stale = [time.monotonic()], [bool(todo)]
        bar = None
        if progress:
            from tqdm import tqdm

            bar = tqdm(total=len(rows), initial=len(done), unit="run", file=sys.stderr)

        def finished(chunk_rows: list[Row], metrics: list[dict]) -> None:
            recs = [_record(r, m) for r, m in zip(chunk_rows, metrics, strict=True)]
            append_rows(rows_path, recs)
            done.update((r["id"], r) for r in recs)
            figs = time.monotonic() - last_fig[0] >= FIGURE_INTERVAL_S or len(done) == len(rows)
            write_outputs(out, spec, list(done.values()), len(rows), figures=figs)
            last_fig[0], stale[0] = (time.monotonic(), False) if figs else (last_fig[0], True)
            if bar is not None:
                bar.update(len(recs))
            if on_chunk is not None:
                on_chunk(recs)

        try:
            write_outputs(out, spec, list(done.values()), len(rows), figures=not todo)
            if backend == "ray" and todo:
                from . import sweep_ray

                size = chunk or max(1, math.ceil(len(todo) / (2 * n_workers)))
                sweep_ray.run_chunks(make_chunks(todo, size), finished)
            else:
                for ch in make_chunks(todo, chunk):
                    finished(ch, run_chunk([r.cfg for r in ch], nthread))
            if stale[0]:  # e.g. Ray lost a chunk: the figures of what did finish
                write_outputs(out, spec, list(done.values()), len(rows))
        finally:
            if bar is not None:
                bar.close()
    return sorted(done.values(), key=lambda r: r["index"])


# ----------------------------------------------------------------------------- CLI


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", help="scenario name (see `atcr-mj list`)")
    p.add_argument("--grid", action="append", default=[], metavar="KEY=A:B:N|V1,V2,...",
                   help="a swept config key: N values from A to B inclusive, or a list "
                   "(repeatable; the first two axes are the heatmap axes)")
    p.add_argument("--controller", help="comma list of controllers (default ppc)")
    p.add_argument("--observer", help="comma list of observers, crossed with --controller "
                   "(default asmdob)")
    p.add_argument("--method", help="comma list of CONTROLLER+OBSERVER pairs, e.g. "
                   "ppc+asmdob,pid+none (instead of crossing --controller and --observer)")
    p.add_argument("--repeats", type=int, default=1, help="runs per point, seeds S, S+1, ...")
    p.add_argument("--seed", type=int, default=0, help="first seed S (default 0)")
    p.add_argument("--engine", help="override the scenario's engine (mujoco gets the 100 Hz "
                   "physics gains, as in `atcr-mj run`)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="fixed override of every run (repeatable)")
    p.add_argument("--backend", default="batch", help="batch (this process) or ray "
                   "(needs pip install 'atcr-mj[ray]')")
    p.add_argument("--workers", type=int, help="ray: CPUs of the local cluster (default all)")
    p.add_argument("--address", help="ray: join this cluster instead of starting one")
    p.add_argument("--nthread", type=int, help="batch: MuJoCo threads per batch (default: "
                   "one per CPU)")
    p.add_argument("--chunk", type=int, default=0, help="at most N rows per simulate_many "
                   "call, i.e. per persisted step (0 = a whole batch group)")
    p.add_argument("--out", type=Path, help="output folder (default renders/<scenario>/sweep)")


def cli(args: argparse.Namespace) -> int:
    """Parse, run :func:`sweep`, print the envelope. Exit 0 even if some rows failed."""
    grid: dict[str, list] = {}
    for text in args.grid:
        key, values = parse_grid(text)
        if key in grid:
            raise ConfigError(key, "given twice as --grid")
        grid[key] = values
    methods = parse_methods(args.method, args.controller, args.observer)
    fixed = dict(parse_set(args.set))
    out = args.out or RENDERS / args.scenario / "sweep"
    t0 = time.perf_counter()
    rows = sweep(args.scenario, grid, methods, repeats=args.repeats, seed=args.seed,
                 fixed=fixed, out=out, backend=args.backend, workers=args.workers,
                 address=args.address, nthread=args.nthread, progress=sys.stderr.isatty(),
                 chunk=args.chunk, engine=args.engine)
    print((out / "envelope.md").read_text())
    failed = sum(bool(r["failed"]) for r in rows)
    print(f"{args.scenario}: {len(rows)} runs ({failed} failed) in "
          f"{time.perf_counter() - t0:.1f} s -> {out}")
    return 0


__all__ = ["Row", "add_arguments", "cli", "envelope", "expand", "parse_grid", "parse_methods",
           "read_rows", "row_id", "run_chunk", "sweep"]
