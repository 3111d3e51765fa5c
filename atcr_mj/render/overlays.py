"""What the video draws over the scene: colours, user geoms (lines, spheres) and the text.

Overlay geoms are appended to the ``MjvScene`` after ``update_scene`` (:class:`GeomWriter`);
the text is written into the rendered image (:func:`overlay_text`, drawn by
:func:`atcr_mj.render.text.draw_text`).
"""

from __future__ import annotations

import math
from typing import Any

import mujoco
import numpy as np

from .text import signed

Z_OVERLAY = 0.012  # overlay height above the floor (m), avoids z-fighting
GREEN = (0.10, 0.85, 0.25, 1.0)
AMBER = (1.00, 0.70, 0.00, 1.0)
RED = (0.95, 0.10, 0.10, 1.0)
PATH_RGBA = (0.15, 0.45, 1.00, 1.0)
TRAIL_RGBA = (1.00, 0.50, 0.05, 1.0)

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


def funnel_ratio(e: np.ndarray, bound: np.ndarray) -> float:
    """``max(|e_x|/b_x, |e_y|/b_y)``: how much of the funnel the error uses (nan if unknown)."""
    b, e = np.asarray(bound)[:2], np.asarray(e)[:2]
    if not (np.all(np.isfinite(b)) and np.all(b > 0) and np.all(np.isfinite(e))):
        return math.nan
    return float(np.max(np.abs(e) / b))


def subsample(n: int, max_points: int) -> np.ndarray:
    """At most ``max_points`` indices of ``range(n)``, always with the first and last."""
    if n <= max_points:
        return np.arange(n)
    return np.unique(np.linspace(0, n - 1, max_points).round().astype(int))


def overlay_text(name: str, t: float, u: np.ndarray, e: np.ndarray, ratio: float,
                 phase: str | None = None) -> tuple[list[str], list[tuple[int, int, int]]]:
    """The text lines of one frame and their RGB colours (the funnel line is colour-coded).

    ``u = (v, ω)`` is the commanded input, ``e = (e_x, e_y, e_θ)`` the world-frame error;
    ``phase`` (a collection cycle's) is a last, yellow line.
    """
    v, om = (float(a) for a in u[:2])
    ex, ey, eth = (float(a) for a in e[:3])
    name = str(name or "")[:24]
    lines = [
        f"{name}   t = {t:.2f} s".strip(),
        f"v = {signed(v, '.2f', plus=False)} m/s   ω = {signed(om, '.2f', plus=False)} rad/s",
        f"e_x = {signed(ex, '.3f')} m   e_y = {signed(ey, '.3f')} m",
        f"e_θ = {signed(eth, '.3f')} rad",
        (f"funnel usage {100 * ratio:.0f} %" if np.isfinite(ratio) else "funnel usage n/a"),
    ]
    white = (255, 255, 255)
    red, green, blue, _ = funnel_color(ratio)
    fc = (int(255 * red), int(255 * green), int(255 * blue))
    if phase is None:
        return lines, [white, white, white, white, fc]
    return [*lines, phase], [white, white, white, white, fc, (255, 220, 60)]


class GeomWriter:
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

    def rectangle(self, center: np.ndarray, half: np.ndarray, z: float, rgba: Any,
                  width: float) -> None:
        """Axis-aligned rectangle ``center ± half`` at height ``z`` (closed polyline)."""
        (cx, cy), (bx, by) = center[:2], half[:2]
        self.polyline(np.array([[cx - bx, cy - by, z], [cx + bx, cy - by, z],
                                [cx + bx, cy + by, z], [cx - bx, cy + by, z],
                                [cx - bx, cy - by, z]]), rgba, width)
