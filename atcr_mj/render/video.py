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
private model copy. Pillow writes the scenario name, ``t``, ``v``, ``ω``, the errors with
their units and the funnel usage (coloured like the rectangle) into the top-left corner.

Cameras: ``"track"`` follows the robot (distance 4 m, elevation −35°), ``"top"`` is an
orthographic camera looking straight down at the bounding box of the reference path and the
robot path (+ ``top_margin``), ``"both"`` puts track (left) and top (right) side by side:
**the output is then ``2 * width`` wide**, each half the full ``width × height`` view.

Speed (2 cores, llvmpipe, 640x480): ~120 fps raw without shadows and with offsamples 0; the
4096 shadow map costs ~10x. Defaults therefore disable shadows and multisampling.

This module is the public entry; the parts live in :mod:`~atcr_mj.config.video`
(settings and their check), :mod:`~atcr_mj.render.renderer` (frames),
:mod:`~atcr_mj.render.camera`, :mod:`~atcr_mj.render.overlays`, :mod:`~atcr_mj.render.text`
and :mod:`~atcr_mj.render.encode` (MP4).
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import numpy as np

from ..config.video import CAMERAS, MAX_FRAMEBUFFER, VideoConfig
from ..trace import Trace
from ..world.scene import Scene
from .encode import render_video
from .gl import RenderUnavailable
from .overlays import funnel_color, mu_color
from .renderer import TraceRenderer
from .text import draw_text

__all__ = [
    "CAMERAS",
    "MAX_FRAMEBUFFER",
    "RenderUnavailable",
    "TraceRenderer",
    "VideoConfig",
    "draw_text",
    "funnel_color",
    "iter_frames",
    "mu_color",
    "render_frame",
    "render_video",
]


def iter_frames(trace: Trace, cfg: Any = None, video: VideoConfig | None = None,
                scene: Scene | None = None) -> Iterator[np.ndarray]:
    """Generator of all video frames of ``trace`` (opens and closes its own renderer)."""
    with TraceRenderer(trace, cfg, video, scene) as r:
        yield from r.frames()


def render_frame(trace: Trace, t: float, cfg: Any = None, video: VideoConfig | None = None,
                 overlays: bool | None = None, scene: Scene | None = None) -> np.ndarray:
    """One RGB frame at the recorded tick nearest ``t`` (with or without overlays)."""
    with TraceRenderer(trace, cfg, video, scene) as r:
        return r.frame(t, overlays)
