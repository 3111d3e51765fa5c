"""The recorded time series of a run: what metrics, plots, video and reports read.

Arrays have a leading time axis ``K`` and a batch axis ``N``: ``q`` is ``(K, N, 3)``. A
saved ``trace.npz`` holds one run (``N = 1`` squeezed away): ``t (K,)``, ``q (K, 3)`` (the
true pose), ``q_est`` (the estimate the controller and observer saw), ``q_ref (K, 3)`` =
``[x_d, y_d, φ]``, ``e`` (error of the true pose), ``e_est`` (the controller's own error, of
the estimate), ``u`` (commanded), ``u_applied``, ``d_true``, ``d_hat``, ``rho``, ``bound``
(``ε ρ``), ``margin`` (``1 − |e|/(ε ρ)``), and any engine extras (slip, wheel speeds,
torques, hitch force) under their own names.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .errors import ConfigError
from .jsonsafe import plain
from .outdir import atomic_path

Array = np.ndarray

AXES = ("x", "y", "theta")
"""Names of the pose and error axes, in the order of every ``(…, 3)`` array."""
RENDERS = Path("renders")
"""Default root of every output folder (``renders/<scenario>/…``)."""
META_PREFIX = "meta_"
"""``trace.npz`` holds each ``meta`` entry but the model hash (its own field of the
provenance) as JSON text under ``meta_<key>``: a supervisor's summary, e.g. the collection
cycle's ``meta["docking"]`` as ``meta_docking``."""
UNSAVED_META = ("model_sha256",)
CORE = ("q", "p_ref", "v_ref", "phi", "e", "u", "u_applied", "d_true", "d_hat", "rho", "bound")


@dataclass
class Trace:
    """Recorded arrays ``(K, N, …)``; ``faults[i]``/``fault_times[i]`` say how run ``i`` ended
    and ``lengths[i]`` how many ticks of it are valid (all ``K`` unless it diverged)."""

    t: Array
    data: dict[str, Array]
    faults: list[str | None] = field(default_factory=list)
    fault_times: list[float | None] = field(default_factory=list)
    lengths: Array | None = None
    meta: dict = field(default_factory=dict)
    # buffer shape of a trace being recorded (set by allocate(), read by put())
    _K: int = field(default=0, init=False, repr=False, compare=False)
    _n: int = field(default=0, init=False, repr=False, compare=False)

    @property
    def fault(self) -> str | None:
        """The fault of a single-run trace (``None`` if it ran to the end)."""
        return self.faults[0] if self.faults else None

    @property
    def fault_time(self) -> float | None:
        return self.fault_times[0] if self.fault_times else None

    # -------------------------------------------------------------- recording
    @classmethod
    def allocate(cls, K: int, n: int) -> Trace:
        tr = cls(np.zeros(K), {})
        tr._K, tr._n = K, n
        return tr

    def put(self, k: int, t: float, extras: dict[str, Array], **values: Array) -> None:
        """Record tick ``k``; a value without the batch axis (``rho``, ``bound``) or with a
        batch axis of 1 (the reference, shared by the runs) is broadcast."""
        self.t[k] = t
        data = self.data
        for group in (values, extras):
            for name, val in group.items():
                buf = data.get(name)
                if buf is None:
                    arr = np.asarray(val, dtype=float)
                    if arr.ndim == 0 or (name in ("rho", "bound") and arr.ndim == 1):
                        arr = np.broadcast_to(arr, (self._n,) + arr.shape)
                    elif arr.shape[0] == 1:
                        arr = np.broadcast_to(arr, (self._n,) + arr.shape[1:])
                    buf = data[name] = np.full((self._K,) + arr.shape, np.nan)
                buf[k] = val  # numpy broadcasts (3,) into (N, 3)

    def fill(self, K: int, **tables: Array) -> None:
        """Record the first ``K`` ticks of time-only quantities at once: ``tables[name]`` is
        ``(≥ K, …)``, one row per tick shared by the runs (what :meth:`put` would have
        broadcast row by row: the reference, ``rho``, ``bound``)."""
        for name, table in tables.items():
            buf = self.data.get(name)
            if buf is None:
                buf = self.data[name] = np.full((self._K, self._n) + table.shape[1:], np.nan)
            buf[:K] = table[:K, None]

    def truncate(self, K: int) -> Trace:
        return Trace(self.t[:K].copy(), {k: v[:K].copy() for k, v in self.data.items()})

    # -------------------------------------------------------------- access
    def __getitem__(self, name: str) -> Array:
        return self.data[name]

    @property
    def n(self) -> int:
        return self.data["q"].shape[1]

    @property
    def q_ref(self) -> Array:
        return np.concatenate([self.data["p_ref"], self.data["phi"][..., None]], axis=-1)

    @property
    def margin(self) -> Array:
        return 1.0 - np.abs(self.data["e"]) / self.data["bound"]

    def run(self, i: int) -> Trace:
        """The ``i``-th run of a batch as an ``N = 1`` trace (cut at its last valid tick)."""
        K = int(self.lengths[i]) if self.lengths is not None else len(self.t)
        return Trace(self.t[:K], {k: v[:K, i : i + 1] for k, v in self.data.items()},
                     [self.faults[i]] if self.faults else [],
                     [self.fault_times[i]] if self.fault_times else [],
                     np.array([K]), dict(self.meta))

    # -------------------------------------------------------------- files
    def save(self, path: str | Path) -> None:
        """Write one run (N must be 1) atomically: temporary file, then rename."""
        assert self.n == 1, "save() writes one run; use run(i) first"
        arrays = {k: v[:, 0] for k, v in self.data.items()}
        arrays["q_ref"] = self.q_ref[:, 0]
        arrays["margin"] = self.margin[:, 0]
        for key, value in self.meta.items():  # a supervisor's summary (JSON text)
            if key not in UNSAVED_META:
                arrays[META_PREFIX + key] = np.array(json.dumps(plain(value)))
        # ignore: numpy's stubs (since savez_compressed got a keyword-only allow_pickle:
        # bool, after 2.1) make mypy match **arrays against it; no key is "allow_pickle",
        # and passing allow_pickle=True would store an array of that name on numpy <= 2.1
        atomic_write(path, lambda f: np.savez_compressed(
            f, t=self.t, **arrays))  # type: ignore[arg-type]

    @classmethod
    def load(cls, path: str | Path) -> Trace:
        with np.load(path) as z:
            t = z["t"]
            data = {k: z[k][:, None] for k in z.files
                    if k not in ("t", "q_ref", "margin") and not k.startswith(META_PREFIX)}
            meta = {k.removeprefix(META_PREFIX): json.loads(str(z[k])) for k in z.files
                    if k.startswith(META_PREFIX)}
        return cls(t, data, lengths=np.array([len(t)]), meta=meta)


def check_out_dir(out: str | Path, field: str = "--out") -> None:
    """Raise ``ConfigError(field, …)`` unless ``out`` is, or can be created as, a folder.

    Called before a run starts, so that a bad ``--out`` costs nothing and loses nothing. The
    nearest existing folder on the path is probed by creating (and at once removing) an empty
    temporary folder in it: ``os.access`` says yes to root for ``/proc`` or a read-only mount.
    """
    import tempfile

    out = Path(out)
    for p in (out, *out.parents):
        try:
            if not p.exists():
                continue
            if not p.is_dir():
                raise ConfigError(field, f"{p} exists and is not a folder; allowed: a folder "
                                  "path (existing, or one that can be created)")
            os.rmdir(tempfile.mkdtemp(prefix=".atcr-mj-probe-", dir=p))
        except OSError as exc:
            raise ConfigError(field, f"{out} cannot be created or written: {p}: "
                              f"{exc.strerror or exc}; allowed: a writable folder") from None
        return


def path_arg(text: str) -> Path:
    """argparse ``type`` of ``--out``/``--json``: a non-empty path (``--out ""`` would be the
    current folder, where a run's files would land among the user's)."""
    import argparse

    if not text.strip():
        raise argparse.ArgumentTypeError("must not be empty; allowed: a folder or file path "
                                         "(`.` for the current folder)")
    return Path(text)


def atomic_write(path: str | Path, write) -> None:
    """Call ``write(fileobj)`` on a temporary file beside ``path`` (fsynced), then rename it
    onto ``path`` (:func:`atcr_mj.outdir.atomic_path`: the usual file mode, 0644 under umask
    022, and a killed run's leftover is removed by the next run into the folder)."""
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
