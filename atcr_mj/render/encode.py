"""H.264 MP4 encoding of a trace's frames (mediapy with the ``imageio-ffmpeg`` binary)."""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Any

from .. import progress as progress_bars
from ..config.video import VideoConfig
from ..outdir import atomic_path
from ..trace import Trace
from ..world.scene import Scene
from .renderer import TraceRenderer


def _ffmpeg_ready() -> Any:
    import imageio_ffmpeg
    import mediapy

    mediapy.set_ffmpeg(imageio_ffmpeg.get_ffmpeg_exe())
    return mediapy


def render_video(trace: Trace, cfg: Any, out_path: Path | str,
                 video: VideoConfig | None = None, scene: Scene | None = None) -> dict:
    """Render ``trace`` to an H.264 MP4 at ``out_path`` (atomic: a temporary file, then
    rename; :func:`~atcr_mj.outdir.atomic_path`, as every other output).

    Returns ``{"frames", "seconds" (video length), "render_fps" (frames per second of
    scene update + render + overlays, encoding excluded), "wall_seconds", "trolleys_drawn",
    "path"}``.
    Raises :class:`~atcr_mj.render.gl.RenderUnavailable` without an OpenGL backend and
    :class:`~atcr_mj.errors.ConfigError` for bad video settings.
    """
    video = video or VideoConfig()
    video.check()
    mediapy = _ffmpeg_ready()
    out_path = Path(out_path)
    wall0 = time.perf_counter()
    render_s, n = 0.0, 0
    # the temporary file's name ends in .tmp, so the container is given (-f mp4)
    with atomic_path(out_path) as tmp, TraceRenderer(trace, cfg, video, scene) as r:
        n_trolleys = r.info.n_trolleys
        times = r.frame_times()
        if not len(times):
            raise ValueError("no frames to render in the requested time window")
        H, W, _ = video.frame_shape
        with mediapy.VideoWriter(tmp, shape=(H, W), fps=video.fps, crf=video.crf,
                                 ffmpeg_args=["-f", "mp4"]) as w:
            for t in progress_bars.track(times, "frame", "video"):
                a = time.perf_counter()
                img = r.frame(float(t))
                render_s += time.perf_counter() - a
                w.add_image(img)
                n += 1
    return {
        "frames": n,
        "seconds": n / video.fps,
        "render_fps": n / render_s if render_s > 0 else math.inf,
        "wall_seconds": time.perf_counter() - wall0,
        "trolleys_drawn": n_trolleys,
        "path": str(out_path),
    }
