"""A command owns its output folder: the files it writes there, and its temporary files.

    with claim(out, RUN_OUTPUTS):        # leftover temp files of a killed run are removed
        ...                              # write metrics.json, trace.npz, figures, ...
    # on success: every file of RUN_OUTPUTS this run did not write again is removed

Why: a folder reused by a second run (``--out`` given twice, or the default
``renders/<scenario>/...``) must hold that run's results only. A rendered run followed by a
``--no-render`` run into the same folder used to leave the first run's figures, report and
video beside the new metrics, and a killed run's temporary files stayed for ever.

* **Owned files** are named by ``fnmatch`` patterns (:data:`RUN_OUTPUTS`,
  :data:`COMPARE_OUTPUTS`, :data:`CALIBRATE_OUTPUTS`): only top-level files of the folder that
  match them are ever removed, so a user's ``notes.txt`` (or a subfolder) survives.
* **Temporary files** are ``.<name>.<8 hex>.tmp`` beside their target ``<name>``
  (:func:`atomic_path`, the one writer of every atomic output: ``metrics.json``,
  ``trace.npz``, ``video.mp4``, …). At the start of a claim the ones whose target is owned
  are removed, and the two names of earlier versions too (``<name><8 chars>.tmp`` and
  ``.video.<8 chars>.mp4``).
* **Written again** means: created, replaced (atomic rename: a new inode) or rewritten in
  place (new mtime) since the claim started. A file of the owned set that is unchanged at
  the end is a previous run's and is removed. A claim that ends with an exception removes
  nothing: a crashed or interrupted run keeps what it had.
* **Resumable folders** (a sweep's or verify's row store, :data:`RESUMABLE_MARKERS`) are never
  cleaned beyond temp files: their rows are the results of earlier invocations.

One run per folder at a time: a second run starting in a folder would remove the first one's
temporary files (a sweep folder is locked for that reason; runs are not).
"""

from __future__ import annotations

import contextlib
import fnmatch
import os
import re
import secrets
from collections.abc import Iterator, Sequence
from pathlib import Path

TEMP_SUFFIX = ".tmp"
TRACEBACKS = "atcr-mj-traceback-*.txt"
"""The CLI's traceback file of an internal error (exit 4), saved beside the results."""
MUJOCO_LOG = "MUJOCO_LOG.TXT"
"""MuJoCo's warning log: in the run's folder (:func:`mujoco_log`), not in the cwd."""

RUN_FIGURES = ("trajectory.png", "errors_funnel.png", "disturbance.png", "inputs.png",
               "slip.png", "sensing.png", "hitch.png", "docking.png", "dock_fit.png")
"""Every figure :func:`atcr_mj.render.run_plots.run_figures` may write."""
COMPARE_FIGURES = ("fig2_path.png", "fig3_observers.png", "fig4_tracking.png",
                   "fig5_errors.png", "fig6_boxplots.png", "fig7_funnel.png")
"""Every figure :func:`atcr_mj.render.compare_plots.compare_figures` may write."""

RUN_OUTPUTS: tuple[str, ...] = ("metrics.json", "trace.npz", "report.md", "video.mp4",
                                *RUN_FIGURES, MUJOCO_LOG, TRACEBACKS)
"""What ``atcr-mj run`` (:func:`atcr_mj.run.run`) may write into its folder."""
COMPARE_OUTPUTS: tuple[str, ...] = ("table.md", "table.csv", "compare.json", "report.md",
                                    *COMPARE_FIGURES, TRACEBACKS)
"""What ``atcr-mj compare`` writes beside its per-method folders (each a run's own)."""
CALIBRATE_OUTPUTS: tuple[str, ...] = ("calibration.json", "calibration.png", MUJOCO_LOG,
                                      TRACEBACKS)
"""What ``atcr-mj calibrate`` writes into its folder."""
RESUMABLE_MARKERS = ("rows.jsonl", "spec.json")
"""Files of a sweep/verify row store: such a folder resumes and is never wiped."""

_TEMP = re.compile(r"\.(?P<target>.+)\.[0-9a-f]{8}" + re.escape(TEMP_SUFFIX))
# the temp names of earlier versions: mkstemp(prefix=name, suffix=".tmp") in atomic_write,
# mkstemp(prefix=".video.", suffix=".mp4") in the video encoder (8 random [a-z0-9_])
_LEGACY_TEMP = re.compile(r"(?P<target>.+)[a-z0-9_]{8}\.tmp")
_LEGACY_VIDEO_TEMP = re.compile(r"\.(?P<stem>.+)\.[a-z0-9_]{8}(?P<ext>\.mp4)")


def temp_target(name: str) -> str | None:
    """The output a temporary file ``name`` was to become, ``None`` if it is not one."""
    if m := _TEMP.fullmatch(name):
        return m["target"]
    if m := _LEGACY_TEMP.fullmatch(name):
        return m["target"]
    if m := _LEGACY_VIDEO_TEMP.fullmatch(name):
        return m["stem"] + m["ext"]
    return None


def create_temp(path: Path) -> Path:
    """Create an empty ``.<name>.<8 hex>.tmp`` beside ``path`` and return it.

    Made with ``O_CREAT | O_EXCL`` and mode ``0o666``: the process umask applies as for any
    file ``open()`` creates (0644 under umask 022), unlike ``mkstemp``'s 0600.
    """
    for _ in range(100):
        tmp = path.with_name(f".{path.name}.{secrets.token_hex(4)}{TEMP_SUFFIX}")
        try:
            fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
        except FileExistsError:
            continue
        os.close(fd)
        return tmp
    raise FileExistsError(f"no free temporary name beside {path}")


@contextlib.contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """A temporary file beside ``path`` to write; renamed onto ``path`` when the block ends.

    On an exception the temporary file is removed and ``path`` is untouched, so a reader
    sees the old file or the complete new one. A killed process leaves the temporary file,
    which the next :func:`claim` of the folder removes.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = create_temp(path)
    try:
        yield tmp
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def owns(name: str, owned: Sequence[str]) -> bool:
    """Whether the file name ``name`` matches one of the ``owned`` patterns."""
    return any(fnmatch.fnmatchcase(name, pat) for pat in owned)


def resumable(folder: Path) -> bool:
    """Whether ``folder`` holds a sweep/verify row store (its rows must survive)."""
    return any((folder / m).exists() for m in RESUMABLE_MARKERS)


def remove_temp_files(folder: Path, owned: Sequence[str]) -> list[Path]:
    """Remove the temporary files in ``folder`` whose target is ``owned``; return them."""
    removed = []
    with contextlib.suppress(FileNotFoundError), os.scandir(folder) as it:
        for entry in it:
            target = temp_target(entry.name)
            if target is not None and owns(target, owned) and not entry.is_dir():
                Path(entry.path).unlink(missing_ok=True)
                removed.append(Path(entry.path))
    return removed


def _stamp(path: Path) -> tuple[int, ...] | None:
    """What changes when ``path`` is replaced or rewritten: inode, size, mtime, ctime."""
    try:
        st = os.stat(path, follow_symlinks=False)
    except FileNotFoundError:
        return None
    return (st.st_dev, st.st_ino, st.st_size, st.st_mtime_ns, st.st_ctime_ns)


def owned_files(folder: Path, owned: Sequence[str]) -> list[Path]:
    """The top-level files (not folders) of ``folder`` that match ``owned``."""
    if not folder.is_dir():
        return []
    return sorted(p for p in folder.iterdir() if owns(p.name, owned) and not p.is_dir())


@contextlib.contextmanager
def claim(folder: str | Path | None, owned: Sequence[str]) -> Iterator[None]:
    """Own ``folder`` for the block: create it, remove its leftover temp files of ``owned``;
    when the block succeeds, remove the files of ``owned`` it did not write again.

    ``folder=None`` (no files) does nothing. Call it after the input is validated: bad
    input must leave the folder as it was.
    """
    if folder is None:
        yield
        return
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    remove_temp_files(folder, owned)
    before = {p: _stamp(p) for p in owned_files(folder, owned)}
    yield  # an exception propagates from here: nothing is removed
    if resumable(folder):
        return
    for path, stamp in before.items():
        if stamp is not None and _stamp(path) == stamp:
            path.unlink(missing_ok=True)


@contextlib.contextmanager
def mujoco_log(folder: str | Path | None) -> Iterator[None]:
    """Route MuJoCo's warning log for the block: into ``folder/MUJOCO_LOG.TXT`` (replaced,
    atomically, only if the block logged something), or, with ``folder=None``, out of the
    working directory: to no file, unless an enclosing block (a run with a folder) or the
    user already sent it elsewhere.

    MuJoCo's default handler appends every warning to ``MUJOCO_LOG.TXT`` in the current
    working directory (and prints it on stderr); :class:`mujoco.MjLogConfig` (MuJoCo >= 4)
    sets the file or turns it off, process-wide, so the old setting is restored afterwards.
    The engines detect warnings from ``mjData.warning`` counters, not from this log, so a
    fault is reported (``metrics.json`` ``fault``) wherever the log goes. Imports MuJoCo:
    only for runs that use it.
    """
    import mujoco

    config = getattr(mujoco, "MjLogConfig", None)
    if config is None:  # an older MuJoCo without the log config: its default stays
        yield
        return
    old, new = config.get(), config.get()
    if folder is None and not (old.logto_file and old.logfile == MUJOCO_LOG):
        yield  # routed by an enclosing block or the user: leave it so
        return
    dest = tmp = None
    if folder is not None:
        dest = Path(folder) / MUJOCO_LOG
        dest.parent.mkdir(parents=True, exist_ok=True)
        tmp = create_temp(dest).resolve()
    if tmp is not None and len(str(tmp).encode()) < 1024:  # mjLogConfig.logfile: char[1024]
        new.logfile = str(tmp)
    else:
        new.logto_file = False
    new.set()
    try:
        yield
    finally:
        old.set()
        if dest is not None and tmp is not None:
            if tmp.exists() and tmp.stat().st_size:
                os.replace(tmp, dest)
            else:
                tmp.unlink(missing_ok=True)
