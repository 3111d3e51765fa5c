"""Offscreen MP4 rendering of a recorded :class:`~atcr_mj.trace.Trace` (never re-simulates).

Each video frame shows the recorded tick nearest to ``t0 + i / fps``: the scene's ``qpos`` is
set from ``trace["qpos"]`` when the run recorded it (physics runs), else only the robot's free
joint is posed from ``q = [x, y, θ]`` (z and everything else from ``model.qpos0``), and just
the position stage of ``mj_forward`` runs (kinematics, com, cameras/lights, tendons).

Overlays are user geoms appended to ``renderer.scene`` after ``update_scene``: the reference
path (blue, ≤ ``path_segments`` segments), the robot's trail over the last ``trail_seconds``
(orange), and the funnel ``±ε ρ(t)`` as an axis-aligned rectangle around the current reference
point (errors are world-frame ``q − p_ref``), green while ``max(|e_x|/b_x, |e_y|/b_y) < 0.8``,
amber up to 1, red outside. Floor geoms are tinted by their friction (blue = slippery) on the
private model copy. A 5x7 bitmap font writes ``t``, ``v``, ``ω`` and the errors into the frame.

Cameras: ``"track"`` follows the robot (distance 4 m, elevation −35°), ``"top"`` is an
orthographic camera looking straight down at the bounding box of the reference path and the
robot path (+ ``top_margin``), ``"both"`` puts track (left) and top (right) side by side:
**the output is then ``2 * width`` wide**, each half the full ``width × height`` view.

Speed (2 cores, llvmpipe, 640x480): ~120 fps raw without shadows and with offsamples 0; the
4096 shadow map costs ~10x. Defaults therefore disable shadows and multisampling.
"""

from __future__ import annotations

import copy
import math
import os
import tempfile
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from atcr_mj.render.gl import RenderUnavailable, check_gl
from atcr_mj.trace import Trace
from atcr_mj.world.floor import floor_friction_at
from atcr_mj.world.scene import Scene, build_scene

__all__ = [
    "RenderUnavailable",
    "TraceRenderer",
    "VideoConfig",
    "draw_text",
    "iter_frames",
    "measure_render_fps",
    "mu_color",
    "render_frame",
    "render_frames",
    "render_video",
]

CAMERAS = ("track", "top", "both")
Z_OVERLAY = 0.012  # overlay height above the floor (m), avoids z-fighting
GREEN = (0.10, 0.85, 0.25, 1.0)
AMBER = (1.00, 0.70, 0.00, 1.0)
RED = (0.95, 0.10, 0.10, 1.0)
PATH_RGBA = (0.15, 0.45, 1.00, 1.0)
TRAIL_RGBA = (1.00, 0.50, 0.05, 1.0)


@dataclass
class VideoConfig:
    """Video settings (frame size, camera, quality, overlays)."""

    width: int = field(default=640, metadata={"help": "frame width (px, even); 'both' doubles it"})
    height: int = field(default=480, metadata={"help": "frame height (px, even)"})
    fps: float = field(default=30.0, metadata={"help": "video frame rate (frames per sim second)"})
    camera: str = field(
        default="track",
        metadata={"help": "track | top | both (side by side, output 2*width wide)"},
    )
    shadows: bool = field(default=False, metadata={"help": "shadow mapping (~4-10x slower)"})
    shadow_size: int = field(default=1024, metadata={"help": "shadow map size when shadows on"})
    multisample: int = field(default=0, metadata={"help": "MSAA samples (vis.quality.offsamples)"})
    overlays: bool = field(
        default=True, metadata={"help": "draw reference path, trail, funnel and text"}
    )
    text: bool = field(default=True, metadata={"help": "draw the t/v/w/error text (with overlays)"})
    trail_seconds: float = field(default=5.0, metadata={"help": "robot trail length (s)"})
    path_segments: int = field(default=400, metadata={"help": "max reference path segments"})
    trail_segments: int = field(default=200, metadata={"help": "max trail segments"})
    line_width: float = field(default=2.0, metadata={"help": "overlay line width (px at 480 px)"})
    tint_friction: bool = field(default=True, metadata={"help": "colour floor geoms by mu"})
    track_distance: float = field(default=4.0, metadata={"help": "track camera distance (m)"})
    track_elevation: float = field(default=-35.0, metadata={"help": "track camera elevation (deg)"})
    track_azimuth: float = field(
        default=135.0, metadata={"help": "track camera azimuth (deg, world frame)"}
    )
    follow_heading: bool = field(
        default=False, metadata={"help": "track camera azimuth follows the robot heading"}
    )
    top_margin: float = field(default=0.6, metadata={"help": "top camera margin around paths (m)"})
    t_start: float = field(default=-math.inf, metadata={"help": "first frame time (s)"})
    t_end: float = field(default=math.inf, metadata={"help": "last frame time (s)"})
    crf: float = field(default=20.0, metadata={"help": "H.264 constant rate factor"})
    max_geom: int = field(default=10000, metadata={"help": "scene geom capacity"})

    def validate(self) -> VideoConfig:
        if self.camera not in CAMERAS:
            raise ValueError(f"camera must be one of {', '.join(CAMERAS)}, got {self.camera!r}")
        if self.width < 16 or self.height < 16 or self.width % 2 or self.height % 2:
            raise ValueError(f"width/height must be even and >= 16, got "
                             f"{self.width}x{self.height}")
        if not self.fps > 0:
            raise ValueError(f"fps must be > 0, got {self.fps}")
        return self

    @property
    def frame_shape(self) -> tuple[int, int, int]:
        """(H, W, 3) of the output frames."""
        w = 2 * self.width if self.camera == "both" else self.width
        return (self.height, w, 3)


# ----------------------------------------------------------------------------- colours


_MU_STOPS = np.array([0.0, 0.3, 0.6, 1.0])
_MU_RGB = np.array([
    [0.10, 0.30, 0.90],  # ice / wet: deep blue
    [0.35, 0.62, 0.95],  # light blue
    [0.72, 0.74, 0.76],  # neutral grey
    [0.72, 0.56, 0.36],  # grippy: tan
])


def mu_color(mu: float) -> np.ndarray:
    """RGBA (float32) of a floor with sliding friction ``mu`` (blue = slippery)."""
    m = float(np.clip(mu, _MU_STOPS[0], _MU_STOPS[-1]))
    rgb = [np.interp(m, _MU_STOPS, _MU_RGB[:, i]) for i in range(3)]
    return np.array([*rgb, 1.0], dtype=np.float32)


def funnel_color(ratio: float) -> tuple[float, float, float, float]:
    """Green below 0.8 of the funnel, amber up to 1, red outside (or unknown)."""
    if not np.isfinite(ratio) or ratio >= 1.0:
        return RED
    return GREEN if ratio < 0.8 else AMBER


# ----------------------------------------------------------------------------- text

# 5x7 glyphs, rows top to bottom, '#' = ink. Lowercase text is drawn in uppercase.
_FONT_SRC = {
    "0": ".###.|#...#|#..##|#.#.#|##..#|#...#|.###.",
    "1": "..#..|.##..|..#..|..#..|..#..|..#..|.###.",
    "2": ".###.|#...#|....#|...#.|..#..|.#...|#####",
    "3": "#####|...#.|..#..|...#.|....#|#...#|.###.",
    "4": "...#.|..##.|.#.#.|#..#.|#####|...#.|...#.",
    "5": "#####|#....|####.|....#|....#|#...#|.###.",
    "6": "..##.|.#...|#....|####.|#...#|#...#|.###.",
    "7": "#####|....#|...#.|..#..|.#...|.#...|.#...",
    "8": ".###.|#...#|#...#|.###.|#...#|#...#|.###.",
    "9": ".###.|#...#|#...#|.####|....#|...#.|.##..",
    "A": ".###.|#...#|#...#|#####|#...#|#...#|#...#",
    "B": "####.|#...#|#...#|####.|#...#|#...#|####.",
    "C": ".###.|#...#|#....|#....|#....|#...#|.###.",
    "D": "###..|#..#.|#...#|#...#|#...#|#..#.|###..",
    "E": "#####|#....|#....|####.|#....|#....|#####",
    "F": "#####|#....|#....|####.|#....|#....|#....",
    "G": ".###.|#...#|#....|#.###|#...#|#...#|.####",
    "H": "#...#|#...#|#...#|#####|#...#|#...#|#...#",
    "I": ".###.|..#..|..#..|..#..|..#..|..#..|.###.",
    "J": "..###|...#.|...#.|...#.|...#.|#..#.|.##..",
    "K": "#...#|#..#.|#.#..|##...|#.#..|#..#.|#...#",
    "L": "#....|#....|#....|#....|#....|#....|#####",
    "M": "#...#|##.##|#.#.#|#.#.#|#...#|#...#|#...#",
    "N": "#...#|#...#|##..#|#.#.#|#..##|#...#|#...#",
    "O": ".###.|#...#|#...#|#...#|#...#|#...#|.###.",
    "P": "####.|#...#|#...#|####.|#....|#....|#....",
    "Q": ".###.|#...#|#...#|#...#|#.#.#|#..#.|.##.#",
    "R": "####.|#...#|#...#|####.|#.#..|#..#.|#...#",
    "S": ".####|#....|#....|.###.|....#|....#|####.",
    "T": "#####|..#..|..#..|..#..|..#..|..#..|..#..",
    "U": "#...#|#...#|#...#|#...#|#...#|#...#|.###.",
    "V": "#...#|#...#|#...#|#...#|#...#|.#.#.|..#..",
    "W": "#...#|#...#|#...#|#.#.#|#.#.#|#.#.#|.#.#.",
    "X": "#...#|#...#|.#.#.|..#..|.#.#.|#...#|#...#",
    "Y": "#...#|#...#|.#.#.|..#..|..#..|..#..|..#..",
    "Z": "#####|....#|...#.|..#..|.#...|#....|#####",
    " ": ".....|.....|.....|.....|.....|.....|.....",
    ".": ".....|.....|.....|.....|.....|.##..|.##..",
    ",": ".....|.....|.....|.....|.##..|..#..|.#...",
    ":": ".....|.##..|.##..|.....|.##..|.##..|.....",
    "-": ".....|.....|.....|#####|.....|.....|.....",
    "+": ".....|..#..|..#..|#####|..#..|..#..|.....",
    "=": ".....|.....|#####|.....|#####|.....|.....",
    "/": ".....|....#|...#.|..#..|.#...|#....|.....",
    "%": "##...|##..#|...#.|..#..|.#...|#..##|...##",
    "(": "...#.|..#..|.#...|.#...|.#...|..#..|...#.",
    ")": ".#...|..#..|...#.|...#.|...#.|..#..|.#...",
    "_": ".....|.....|.....|.....|.....|.....|#####",
    "|": "..#..|..#..|..#..|..#..|..#..|..#..|..#..",
    "<": "...#.|..#..|.#...|#....|.#...|..#..|...#.",
    ">": ".#...|..#..|...#.|....#|...#.|..#..|.#...",
    "?": ".###.|#...#|....#|...#.|..#..|.....|..#..",
    "[": ".###.|.#...|.#...|.#...|.#...|.#...|.###.",
    "]": ".###.|...#.|...#.|...#.|...#.|...#.|.###.",
    "#": ".#.#.|.#.#.|#####|.#.#.|#####|.#.#.|.#.#.",
    "*": ".....|..#..|#.#.#|.###.|#.#.#|..#..|.....",
}
_GLYPHS = {
    c: np.array([[ch == "#" for ch in row] for row in s.split("|")], dtype=bool)
    for c, s in _FONT_SRC.items()
}
_SCALED: dict[tuple[str, int], np.ndarray] = {}


def _glyph(c: str, scale: int) -> np.ndarray:
    key = (c, scale)
    g = _SCALED.get(key)
    if g is None:
        base = _GLYPHS.get(c.upper(), _GLYPHS["?"])
        g = _SCALED[key] = np.kron(base, np.ones((scale, scale), dtype=bool))
    return g


def draw_text(
    img: np.ndarray,
    lines: list[str],
    x: int = 6,
    y: int = 6,
    scale: int = 2,
    colors: list[tuple[int, int, int]] | None = None,
    background: bool = True,
) -> np.ndarray:
    """Draw ``lines`` of 5x7 bitmap text into ``img`` (H, W, 3 uint8) in place; returns it.

    ``scale`` is the pixel size of one font dot; ``colors`` one RGB per line (default white).
    ``background`` darkens the text box for contrast. Text outside the image is clipped.
    """
    adv, lh = 6 * scale, 9 * scale
    H, W = img.shape[:2]
    if background and lines:
        w = max(len(s) for s in lines) * adv + 2 * scale
        y0, y1 = max(y - scale, 0), min(y + len(lines) * lh, H)
        x0, x1 = max(x - scale, 0), min(x + w, W)
        if y1 > y0 and x1 > x0:
            box = img[y0:y1, x0:x1]
            box[:] = (box.astype(np.uint16) * 3 // 8).astype(np.uint8)
    for i, s in enumerate(lines):
        col = np.array(colors[i] if colors else (255, 255, 255), dtype=np.uint8)
        gy = y + i * lh
        for j, c in enumerate(s):
            if c == " ":
                continue
            g = _glyph(c, scale)
            gx = x + j * adv
            h, w = min(g.shape[0], H - gy), min(g.shape[1], W - gx)
            if h <= 0 or w <= 0 or gy < 0 or gx < 0:
                continue
            img[gy : gy + h, gx : gx + w][g[:h, :w]] = col
    return img


# ----------------------------------------------------------------------------- helpers


def _subsample(n: int, max_points: int) -> np.ndarray:
    """At most ``max_points`` indices of ``range(n)``, always with the first and last."""
    if n <= max_points:
        return np.arange(n)
    return np.unique(np.linspace(0, n - 1, max_points).round().astype(int))


def _yaw_quat(theta: float) -> np.ndarray:
    return np.array([math.cos(theta / 2), 0.0, 0.0, math.sin(theta / 2)])


class _GeomWriter:
    """Appends user geoms to an ``MjvScene`` (silently stops at ``maxgeom``)."""

    _I = np.eye(3).ravel()
    _Z = np.zeros(3)

    def __init__(self, scene: mujoco.MjvScene):
        self.scene = scene

    def _next(self) -> mujoco.MjvGeom | None:
        s = self.scene
        if s.ngeom >= s.maxgeom:
            return None
        g = s.geoms[s.ngeom]
        s.ngeom += 1
        return g

    def polyline(self, pts: np.ndarray, rgba: Any, width: float) -> None:
        """Line segments through ``pts`` (M, 3)."""
        rgba = np.asarray(rgba, dtype=np.float32)
        line = mujoco.mjtGeom.mjGEOM_LINE
        for a, b in zip(pts[:-1], pts[1:], strict=True):
            g = self._next()
            if g is None:
                return
            mujoco.mjv_initGeom(g, line, self._Z, self._Z, self._I, rgba)
            mujoco.mjv_connector(g, line, width, a, b)

    def sphere(self, pos: np.ndarray, radius: float, rgba: Any) -> None:
        g = self._next()
        if g is not None:
            mujoco.mjv_initGeom(g, mujoco.mjtGeom.mjGEOM_SPHERE, np.array([radius, 0, 0]),
                                np.asarray(pos, float), self._I,
                                np.asarray(rgba, dtype=np.float32))


# ----------------------------------------------------------------------------- renderer


class TraceRenderer:
    """Renders frames of one recorded run (batch index ``run``) of a trace.

    ``scene`` overrides the scene built from ``cfg`` (its model is copied, never modified).
    Without ``scene``, the scene is ``build_scene(cfg.robot, cfg.trolley, cfg.floor, n)`` with
    ``n = cfg.trolleys`` for physics traces that recorded ``qpos`` and ``n = 0`` otherwise
    (kinematic runs; towed trolleys cannot be posed from ``q`` alone).
    Use as a context manager or call :meth:`close`.
    """

    def __init__(
        self,
        trace: Trace,
        cfg: Any = None,
        video: VideoConfig | None = None,
        scene: Scene | None = None,
        run: int = 0,
    ):
        self.video = video = (video or VideoConfig()).validate()
        check_gl()
        self.cfg = cfg
        t = np.asarray(trace.t, dtype=float)
        q = np.asarray(trace["q"])[:, run]
        ok = np.isfinite(t) & np.all(np.isfinite(q), axis=1)
        if not ok.any():
            raise ValueError("trace has no finite samples of t and q")
        self.t, self.q = t[ok], q[ok]
        order = np.argsort(self.t, kind="stable")
        self.t, self.q = self.t[order], self.q[order]
        sel = np.flatnonzero(ok)[order]

        def col(name: str, dim: int) -> np.ndarray:
            if name in trace.data:
                return np.asarray(trace[name])[sel, run].reshape(len(sel), -1)
            return np.full((len(sel), dim), np.nan)

        self.p_ref, self.e, self.bound, self.u = (
            col("p_ref", 2), col("e", 3), col("bound", 3), col("u", 2))
        self.qpos = col("qpos", 0) if "qpos" in trace.data else None

        if scene is None:
            n_tr = int(getattr(cfg, "trolleys", 0) or 0)
            if getattr(cfg, "engine", "kinematic") == "kinematic" or self.qpos is None:
                n_tr = 0
            scene = build_scene(getattr(cfg, "robot", None), getattr(cfg, "trolley", None),
                                getattr(cfg, "floor", None), n_tr)
        self.info = scene.info
        self.model = model = copy.copy(scene.model)
        if self.qpos is not None and self.qpos.shape[1] != model.nq:
            raise ValueError(f"trace qpos has {self.qpos.shape[1]} columns but the scene has "
                             f"nq={model.nq}; render with the run's scenario config")
        qual = model.vis.quality
        qual.shadowsize = int(video.shadow_size) if video.shadows else 0
        qual.offsamples = max(int(video.multisample), 0)
        gl = model.vis.global_
        gl.offwidth = max(int(gl.offwidth), video.width)
        gl.offheight = max(int(gl.offheight), video.height)
        self.data = mujoco.MjData(model)
        self._floor_mu: np.ndarray | None = None
        self._tint(0.0 if not len(self.t) else float(self.t[0]))
        self.renderer = mujoco.Renderer(model, video.height, video.width, max_geom=video.max_geom)
        self.option = mujoco.MjvOption()
        if not video.shadows:
            self.renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = False
        self._path = self._reference_path()
        self._top = self._top_camera()
        self._track = mujoco.MjvCamera()
        self._track.type = mujoco.mjtCamera.mjCAMERA_FREE
        self._track.distance = video.track_distance
        self._track.elevation = video.track_elevation
        self._track.azimuth = video.track_azimuth
        self._line_w = max(1.0, video.line_width * video.height / 480)
        self._scale = max(1, round(video.height / 240))

    # ------------------------------------------------------------------ setup
    def _tint(self, t: float) -> None:
        """Colour floor geoms by their friction at time ``t`` (re-tints only on change)."""
        if not self.video.tint_friction:
            return
        info = self.info
        floor_cfg = getattr(self.cfg, "floor", None)
        mu = (floor_friction_at(t, floor_cfg, info.floor_mu) if floor_cfg is not None
              else np.asarray(info.floor_mu, float))
        if self._floor_mu is not None and np.array_equal(mu, self._floor_mu):
            return
        self._floor_mu = mu
        m = self.model
        for gid, mu_i in zip(info.floor_geom_ids, mu, strict=True):
            rgba = mu_color(mu_i)
            if m.geom_matid[gid] >= 0:  # textured base floor: tint the checker, don't darken
                rgba[:3] = 0.5 + 0.5 * rgba[:3] / rgba[:3].max()
            m.geom_rgba[gid] = rgba

    def _reference_path(self) -> np.ndarray:
        ok = np.all(np.isfinite(self.p_ref), axis=1)
        p = self.p_ref[ok]
        if len(p) < 2:
            return np.zeros((0, 3))
        idx = _subsample(len(p), self.video.path_segments + 1)
        return np.column_stack([p[idx], np.full(len(idx), Z_OVERLAY)])

    def _top_camera(self) -> mujoco.MjvCamera:
        pts = [self.q[:, :2]]
        if len(self._path):
            pts.append(self._path[:, :2])
        xy = np.concatenate(pts)
        lo, hi = xy.min(0), xy.max(0)
        c = (lo + hi) / 2
        half = (hi - lo) / 2 + self.video.top_margin
        aspect = self.video.width / self.video.height
        # orthographic free camera: vis.global_.fovy is then the vertical extent in metres
        self._top_fovy = 2.0 * max(half[1], half[0] / aspect, 1.0)
        cam = mujoco.MjvCamera()
        cam.type = mujoco.mjtCamera.mjCAMERA_FREE
        cam.orthographic = 1
        cam.lookat[:] = [c[0], c[1], 0.0]
        cam.elevation = -90.0
        cam.azimuth = 90.0  # +x to the right, +y up in the image
        cam.distance = 10.0
        return cam

    def project_top(self, xy: np.ndarray) -> np.ndarray:
        """Pixel coordinates ``(col, row)`` of world points ``xy`` (M, 2) at z = 0 in the
        ``"top"`` view (its own panel: add ``width`` for the right half of ``"both"``)."""
        H, W = self.video.height, self.video.width
        s = H / self._top_fovy
        c = np.asarray(self._top.lookat[:2])
        xy = np.asarray(xy, dtype=float).reshape(-1, 2)
        return np.column_stack([W / 2 + (xy[:, 0] - c[0]) * s, H / 2 - (xy[:, 1] - c[1]) * s])

    # ------------------------------------------------------------------ frames
    def frame_times(self) -> np.ndarray:
        """Video frame times ``t0 + i / fps`` over the (clipped) trace time span."""
        v = self.video
        t0 = max(float(self.t[0]), v.t_start)
        t1 = min(float(self.t[-1]), v.t_end)
        if t1 < t0:
            return np.zeros(0)
        n = int(math.floor((t1 - t0) * v.fps + 1e-9)) + 1
        return t0 + np.arange(n) / v.fps

    def tick(self, t: float) -> int:
        """Index of the recorded tick nearest to ``t``."""
        i = int(np.searchsorted(self.t, t))
        if i <= 0:
            return 0
        if i >= len(self.t):
            return len(self.t) - 1
        return i if self.t[i] - t < t - self.t[i - 1] else i - 1

    def _pose(self, k: int) -> None:
        m, d = self.model, self.data
        if self.qpos is not None and np.all(np.isfinite(self.qpos[k])):
            d.qpos[:] = self.qpos[k]
        else:
            d.qpos[:] = m.qpos0
            a = self.info.base_qpos_adr
            x, y, th = self.q[k]
            d.qpos[a : a + 2] = (x, y)
            d.qpos[a + 3 : a + 7] = _yaw_quat(float(th))
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        mujoco.mj_camlight(m, d)
        if m.ntendon:
            mujoco.mj_tendon(m, d)

    def _ratio(self, k: int) -> float:
        b = self.bound[k, :2]
        e = self.e[k, :2]
        if not (np.all(np.isfinite(b)) and np.all(b > 0) and np.all(np.isfinite(e))):
            return math.nan
        return float(np.max(np.abs(e) / b))

    def _draw_overlays(self, k: int) -> None:
        w = _GeomWriter(self.renderer.scene)
        lw = self._line_w
        if len(self._path):
            w.polyline(self._path, PATH_RGBA, lw)
        v = self.video
        k0 = int(np.searchsorted(self.t, self.t[k] - v.trail_seconds))
        if k - k0 >= 1:
            idx = k0 + _subsample(k - k0 + 1, v.trail_segments + 1)
            trail = np.column_stack([self.q[idx, :2], np.full(len(idx), Z_OVERLAY * 1.5)])
            w.polyline(trail, TRAIL_RGBA, lw * 1.5)
        p, b = self.p_ref[k], self.bound[k, :2]
        if np.all(np.isfinite(p)):
            rgba = funnel_color(self._ratio(k))
            w.sphere(np.array([p[0], p[1], Z_OVERLAY]), 0.035, PATH_RGBA)
            if np.all(np.isfinite(b)) and np.all(b > 0):
                bx, by = b
                z = Z_OVERLAY * 2
                rect = np.array([[p[0] - bx, p[1] - by, z], [p[0] + bx, p[1] - by, z],
                                 [p[0] + bx, p[1] + by, z], [p[0] - bx, p[1] + by, z],
                                 [p[0] - bx, p[1] - by, z]])
                w.polyline(rect, rgba, lw * 1.5)

    def _text(self, k: int) -> tuple[list[str], list[tuple[int, int, int]]]:
        t = self.t[k]
        v, om = self.u[k]
        ex, ey, eth = self.e[k]
        ratio = self._ratio(k)
        name = str(getattr(self.cfg, "name", "") or "")
        lines = [
            f"{name[:24]}  T={t:6.2f}S".strip(),
            f"V={v:+.2f}M/S  W={om:+.2f}RAD/S",
            f"EX={ex:+.3f} EY={ey:+.3f} ETH={eth:+.3f}",
            f"FUNNEL {100 * ratio:4.0f}%" if np.isfinite(ratio) else "FUNNEL  N/A",
        ]
        fc = tuple(int(255 * c) for c in funnel_color(ratio)[:3])
        white = (255, 255, 255)
        return lines, [white, white, white, fc]

    def _render_view(self, camera: mujoco.MjvCamera, k: int, overlays: bool,
                     out: np.ndarray) -> None:
        self.renderer.update_scene(self.data, camera, self.option)
        if camera.orthographic:
            # the orthographic extent, set on the scene's GL camera: MuJoCo 4.0 took it from
            # the global fovy in metres, 4.1 from distance·tan(fovy/2); this is neither
            for gl_cam in self.renderer.scene.camera:
                gl_cam.frustum_top = 0.5 * self._top_fovy
                gl_cam.frustum_bottom = -0.5 * self._top_fovy
        if overlays:
            self._draw_overlays(k)
        self.renderer.render(out=out)

    def frame(self, t: float, overlays: bool | None = None) -> np.ndarray:
        """RGB frame (H, W, 3) uint8 of the recorded tick nearest ``t``.

        ``overlays`` (default ``video.overlays``) toggles path/trail/funnel geoms and text.
        """
        v = self.video
        overlays = v.overlays if overlays is None else overlays
        k = self.tick(t)
        self._tint(float(self.t[k]))
        self._pose(k)
        x, y, th = self.q[k]
        self._track.lookat[:] = [x, y, 0.3]
        if v.follow_heading:
            self._track.azimuth = math.degrees(th)
        H, W = v.height, v.width
        img = np.empty(v.frame_shape, dtype=np.uint8)
        if v.camera == "both":
            buf = np.empty((H, W, 3), dtype=np.uint8)
            for i, cam in enumerate((self._track, self._top)):
                self._render_view(cam, k, overlays, buf)
                img[:, i * W : (i + 1) * W] = buf
        else:
            self._render_view(self._track if v.camera == "track" else self._top, k, overlays, img)
        if overlays and v.text:
            lines, colors = self._text(k)
            draw_text(img, lines, 4 * self._scale, 4 * self._scale, self._scale, colors)
        return img

    def frames(self, overlays: bool | None = None) -> Iterator[np.ndarray]:
        """All video frames, in order."""
        for t in self.frame_times():
            yield self.frame(float(t), overlays)

    def close(self) -> None:
        r = getattr(self, "renderer", None)
        if r is not None:
            r.close()
            self.renderer = None

    def __enter__(self) -> TraceRenderer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


# ----------------------------------------------------------------------------- API


def iter_frames(trace: Trace, cfg: Any = None, video: VideoConfig | None = None,
                scene: Scene | None = None) -> Iterator[np.ndarray]:
    """Generator of all video frames of ``trace`` (opens and closes its own renderer)."""
    with TraceRenderer(trace, cfg, video, scene) as r:
        yield from r.frames()


render_frames = iter_frames


def render_frame(trace: Trace, t: float, cfg: Any = None, video: VideoConfig | None = None,
                 overlays: bool | None = None, scene: Scene | None = None) -> np.ndarray:
    """One RGB frame at the recorded tick nearest ``t`` (with or without overlays)."""
    with TraceRenderer(trace, cfg, video, scene) as r:
        return r.frame(t, overlays)


def _ffmpeg_ready() -> Any:
    import imageio_ffmpeg
    import mediapy

    mediapy.set_ffmpeg(imageio_ffmpeg.get_ffmpeg_exe())
    return mediapy


def render_video(trace: Trace, cfg: Any, out_path: Path | str,
                 video: VideoConfig | None = None, scene: Scene | None = None) -> dict:
    """Render ``trace`` to an H.264 MP4 at ``out_path`` (atomic: temp ``.mp4``, then rename).

    Returns ``{"frames", "seconds" (video length), "render_fps" (frames per second of
    scene update + render + overlays, encoding excluded), "wall_seconds", "trolleys_drawn",
    "path"}``.
    Raises :class:`RenderUnavailable` without an OpenGL backend.
    """
    video = (video or VideoConfig()).validate()
    mediapy = _ffmpeg_ready()
    out_path = Path(out_path)
    out_path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=out_path.parent, prefix=f".{out_path.stem}.", suffix=".mp4")
    os.close(fd)
    wall0 = time.perf_counter()
    render_s, n = 0.0, 0
    try:
        with TraceRenderer(trace, cfg, video, scene) as r:
            n_trolleys = r.info.n_trolleys
            times = r.frame_times()
            if not len(times):
                raise ValueError("no frames to render in the requested time window")
            H, W, _ = video.frame_shape
            with mediapy.VideoWriter(tmp, shape=(H, W), fps=video.fps, crf=video.crf) as w:
                for t in times:
                    a = time.perf_counter()
                    img = r.frame(float(t))
                    render_s += time.perf_counter() - a
                    w.add_image(img)
                    n += 1
        os.replace(tmp, out_path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return {
        "frames": n,
        "seconds": n / video.fps,
        "render_fps": n / render_s if render_s > 0 else math.inf,
        "wall_seconds": time.perf_counter() - wall0,
        "trolleys_drawn": n_trolleys,
        "path": str(out_path),
    }


def circle_trace(duration: float = 3.0, rate: float = 30.0, radius: float = 1.0,
                 speed: float = 1.0) -> Trace:
    """Synthetic ``N = 1`` trace on a circle (robot slightly off the reference): benchmarks."""
    t = np.arange(int(round(duration * rate)) + 1) / rate
    a = speed * t / radius
    p_ref = radius * np.column_stack([np.cos(a), np.sin(a)])
    r = radius + 0.08 * np.exp(-t)
    q = np.column_stack([r * np.cos(a - 0.05), r * np.sin(a - 0.05), a - 0.05 + np.pi / 2])
    e = np.column_stack([q[:, :2] - p_ref, q[:, 2] - (a + np.pi / 2)])
    rho = 0.9 * np.exp(-t)[:, None] + np.array([0.1, 0.1, 0.2])
    u = np.column_stack([np.full_like(t, speed), np.full_like(t, speed / radius)])
    return Trace(t, {"q": q[:, None], "p_ref": p_ref[:, None], "e": e[:, None],
                     "bound": rho[:, None], "u": u[:, None]})


def measure_render_fps(n_frames: int = 90, width: int = 640, height: int = 480, *,
                       scene: Scene | None = None, video: VideoConfig | None = None) -> float:
    """Frames per second of :meth:`TraceRenderer.frame` (overlays and text on, no encoding).

    Renders a synthetic circle trace with the default settings (no shadows, offsamples 0)
    unless ``video`` is given; ``scene`` defaults to the robot alone.
    """
    video = video or VideoConfig()
    video = VideoConfig(**{**video.__dict__, "width": width, "height": height})
    trace = circle_trace(duration=max(n_frames / video.fps, 1.0), rate=video.fps)
    with TraceRenderer(trace, None, video, scene) as r:
        times = r.frame_times()
        for t in times[:3]:  # warm-up (shader compile, first upload)
            r.frame(float(t))
        a = time.perf_counter()
        for i in range(n_frames):
            r.frame(float(times[i % len(times)]))
        return n_frames / (time.perf_counter() - a)
