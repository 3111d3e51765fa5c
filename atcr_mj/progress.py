"""Progress bars on stderr: shown on a terminal, silent in pipes, logs and with ``--quiet``.

One place decides whether a bar shows and what it looks like, so call sites never branch::

    from atcr_mj import progress

    with progress.bar(len(rows), "run", "sweep", show=progress_flag) as b:
        for chunk in chunks:
            ...
            b.update(len(chunk))         # a tqdm bar on a terminal, else a no-op
    for t in progress.track(times, "frame", "video"):   # the same over a sequence
        ...

    b = progress.sim_bar(ticks=K + 1, h=0.01, show=progress_flag)   # the closed loop's bar
    with progress.stage("PPC+ASMDOB (1/4)"):                        # prefix of inner bars
        run(cfg, ...)

A bar shows when :func:`enabled` (stderr is a terminal and :func:`set_quiet` was not given
``True``; the CLI sets it from ``--quiet``) and its caller asked for it (``show``, which the
Python API's ``progress: bool`` parameters feed; they default to ``False``). Otherwise the
factories return :class:`NullBar`, with the same methods doing nothing.

A simulation bar shows the simulated time and the real-time factor,
``t=12.3/40 s, 9.1x real time`` (simulated seconds per wall second of the loop: all ``N``
runs of a batch advance together); a counting bar shows what is done, what is left and the
ETA, ``3/8 runs done, 5 left [00:10 elapsed, ETA 00:17, 3.33s/run]``.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Collection, Iterator
from contextlib import contextmanager, nullcontext
from typing import Any, Protocol, TypeVar

from tqdm import tqdm

# a terminal that reports no size (a fresh pty: 0 x 0) gets bars in a 100 x 24 screen; tqdm
# would draw nothing there (width 0; its "rows - 1" of -1 puts every bar off screen)
FALLBACK_SIZE = (100, 24)
_TIMES = "[{elapsed} elapsed, ETA {remaining}"
T = TypeVar("T")
SIM_FORMAT = "{desc}: {percentage:3.0f}%|{bar}| {sim} " + _TIMES + "]"


class Bar(Protocol):
    """What a call site may do with a bar (tqdm's names)."""

    def update(self, n: float = 1) -> object: ...

    def set_postfix_str(self, s: str = "", refresh: bool = True) -> None: ...

    def set_description(self, desc: str | None = None, refresh: bool = True) -> None: ...

    def close(self) -> None: ...

    def __enter__(self) -> Bar: ...

    def __exit__(self, *exc: object) -> None: ...


class NullBar:
    """The bar that shows nothing: what the factories return when no bar is wanted."""

    def update(self, n: float = 1) -> None:
        pass

    def set_postfix_str(self, s: str = "", refresh: bool = True) -> None:
        pass

    def set_description(self, desc: str | None = None, refresh: bool = True) -> None:
        pass

    def close(self) -> None:
        pass

    def __enter__(self) -> NullBar:
        return self

    def __exit__(self, *exc: object) -> None:
        pass


class _Tqdm(tqdm):
    """tqdm with two more format keys, computed only when the bar is redrawn: ``left``
    (``total - n``) and, for a simulation bar (``tick_s > 0``, ``n`` counting control
    ticks from ``t = 0``), ``sim`` = ``t=12.3/40 s, 9.1x real time``."""

    def __init__(self, *args: Any, tick_s: float = 0.0, **kwargs: Any) -> None:
        self.tick_s = tick_s  # before tqdm's __init__, which draws the bar once
        super().__init__(*args, **kwargs)

    @property
    def format_dict(self) -> dict[str, Any]:
        d = super().format_dict
        n, total = d["n"], d["total"] or 0
        d["left"] = max(total - n, 0)
        if self.tick_s > 0:
            t, t_end = max(n - 1, 0) * self.tick_s, max(total - 1, 0) * self.tick_s
            rate = d["rate"] or (n / d["elapsed"] if d["elapsed"] else None)  # ticks / s
            rtf = f"{rate * self.tick_s:.1f}x" if rate else "?x"
            d["sim"] = f"t={t:.1f}/{t_end:g} s, {rtf} real time"
        return d


class _State:
    quiet = False
    labels: list[str] = []
    simulations = 0  # > 0 inside a stage(simulations=True)


def set_quiet(quiet: bool) -> None:
    """Silence every bar (and the chatter that asks :func:`quiet`); the CLI's ``--quiet``."""
    _State.quiet = bool(quiet)


def quiet() -> bool:
    """Whether :func:`set_quiet` silenced the output."""
    return _State.quiet


def enabled() -> bool:
    """Bars may show: stderr is a terminal and the output is not quiet."""
    if _State.quiet:
        return False
    try:
        return bool(sys.stderr.isatty())
    except (AttributeError, ValueError):  # no stderr, or a closed one
        return False


@contextmanager
def stage(label: str | None = None, simulations: bool = False) -> Iterator[None]:
    """Bars made inside get ``label`` in front of their description (``"PPC+ASMDOB
    (1/4) video"``); with ``simulations=True`` the simulation bars of closed loops inside
    show even where their caller passed ``progress=False`` (a sweep's batched chunks, under
    its row bar)."""
    if label:
        _State.labels.append(label)
    _State.simulations += int(simulations)
    try:
        yield
    finally:
        _State.simulations -= int(simulations)
        if label:
            _State.labels.pop()


def _desc(desc: str) -> str:
    return " ".join([*_State.labels, desc]).strip()


def _width() -> dict[str, Any]:
    """tqdm's size options: follow the terminal, or a fixed size when it reports none."""
    try:
        size = os.get_terminal_size(sys.stderr.fileno())
    except (AttributeError, OSError, ValueError):
        size = os.terminal_size((0, 0))
    if size.columns > 0 and size.lines > 0:
        return {"dynamic_ncols": True}
    return {"ncols": FALLBACK_SIZE[0], "nrows": FALLBACK_SIZE[1]}


def bar(total: int, unit: str, desc: str = "", *, show: bool = True, leave: bool = False,
        initial: int = 0) -> Bar:
    """A counting bar of ``total`` items of ``unit`` (done, left, ETA, rate) on stderr when
    ``show`` and :func:`enabled`, else a :class:`NullBar`. ``initial`` items are already
    done (a resumed sweep); ``leave`` keeps the finished bar on screen."""
    if not (show and enabled()):
        return NullBar()
    fmt = ("{desc}: {percentage:3.0f}%|{bar}| {n_fmt}/{total_fmt} " + unit + "s done, "
           "{left} left " + _TIMES + ", {rate_fmt}{postfix}]")
    return _Tqdm(total=total, initial=initial, unit=unit, desc=_desc(desc), leave=leave,
                 file=sys.stderr, bar_format=fmt, **_width())


def track(items: Collection[T], unit: str, desc: str = "", *, show: bool = True) -> Iterator[T]:
    """``items`` one by one under a :func:`bar` (``for t in track(times, "frame",
    "video"):``): a frame loop gets its bar by changing one line."""
    with bar(len(items), unit, desc, show=show) as b:
        for item in items:
            yield item
            b.update()


def sim_bar(ticks: int, h: float, *, show: bool = False, runs: int = 1) -> Bar:
    """The bar of a closed loop of ``ticks`` control ticks (``t = 0, h, …``), one
    :meth:`~Bar.update` per recorded tick: simulated time and real-time factor. Shows when
    ``show`` or inside a ``stage(simulations=True)``, and :func:`enabled`."""
    if not ((show or _State.simulations > 0) and enabled()):
        return NullBar()
    what = f"{runs} runs" if runs > 1 else ("" if _State.labels else "simulation")
    return _Tqdm(total=ticks, unit="tick", desc=_desc(what), leave=False, file=sys.stderr,
                 bar_format=SIM_FORMAT, tick_s=h, **_width())


def writing() -> Any:
    """Context for printing lines to stderr while bars are live: they are cleared first
    and redrawn after (tqdm's external write mode); nothing special without bars."""
    return tqdm.external_write_mode(file=sys.stderr) if enabled() else nullcontext()
