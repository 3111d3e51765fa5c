"""Video settings (:class:`VideoConfig`) and their one check (:meth:`VideoConfig.check`).

It lives with the config (not in :mod:`atcr_mj.render`) so that a scenario config, which
embeds one, imports no renderer.

Imports nothing heavy (no MuJoCo, no GL): the scenario config embeds a ``VideoConfig``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from ..errors import ConfigError

CAMERAS = ("track", "top", "both")
# Largest offscreen framebuffer side (px) the renderer allocates on every backend tried:
# GL_MAX_RENDERBUFFER_SIZE of Mesa's llvmpipe (EGL and OSMesa) and most GPUs. Each view of
# "both" is rendered on its own, so the limit applies to ``width``, not to ``2 * width``.
MAX_FRAMEBUFFER = 16384
CRF_RANGE = (0, 51)  # libx264's constant rate factor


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
    crf: float = field(default=20.0, metadata={"help": "H.264 constant rate factor (0-51)"})
    max_geom: int = field(default=10000, metadata={"help": "scene geom capacity"})

    def __post_init__(self) -> None:
        self.check()

    def check(self, prefix: str = "video.") -> None:
        """Raise :class:`~atcr_mj.errors.ConfigError` naming the first bad field."""
        if self.camera not in CAMERAS:
            raise ConfigError(prefix + "camera", f"unknown value {self.camera!r}; allowed: "
                              + ", ".join(CAMERAS))
        for name in ("width", "height"):
            val = getattr(self, name)
            if isinstance(val, bool) or not isinstance(val, int) or val < 16 or val % 2:
                raise ConfigError(prefix + name,
                                  f"must be an even number of pixels >= 16, got {val}")
            if val > MAX_FRAMEBUFFER:
                raise ConfigError(prefix + name, f"must be <= {MAX_FRAMEBUFFER} pixels (the "
                                  f"largest offscreen framebuffer), got {val}")
        if not (self.fps > 0 and math.isfinite(self.fps)):
            raise ConfigError(prefix + "fps", f"must be > 0, got {self.fps}")
        lo, hi = CRF_RANGE
        if not lo <= self.crf <= hi:
            raise ConfigError(prefix + "crf", f"must be in [{lo}, {hi}] (H.264 constant rate "
                              f"factor, lower = better), got {self.crf}")
        if math.isnan(self.t_start) or math.isnan(self.t_end) or self.t_start > self.t_end:
            raise ConfigError(prefix + "t_start", f"must be <= video.t_end, got t_start="
                              f"{self.t_start}, t_end={self.t_end}")

    @property
    def frame_shape(self) -> tuple[int, int, int]:
        """(H, W, 3) of the output frames."""
        w = 2 * self.width if self.camera == "both" else self.width
        return (self.height, w, 3)
