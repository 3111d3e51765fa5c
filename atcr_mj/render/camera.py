"""The two video cameras and the top view's world-to-pixel projection.

``"track"`` is a free camera following the robot (distance, elevation and azimuth from the
:class:`~atcr_mj.config.video.VideoConfig`); ``"top"`` an orthographic free camera
looking straight down at the bounding box of the given points plus a margin, ``+x`` to the
right and ``+y`` up in the image. Its vertical extent in metres (``fovy``) is set on the
scene's GL cameras by :func:`set_ortho_extent` after every ``update_scene``.
"""

from __future__ import annotations

import mujoco
import numpy as np

from ..config.video import VideoConfig


def track_camera(video: VideoConfig) -> mujoco.MjvCamera:
    """Free camera at ``track_distance``/``track_elevation``/``track_azimuth``."""
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.distance = video.track_distance
    cam.elevation = video.track_elevation
    cam.azimuth = video.track_azimuth
    return cam


def top_camera(xy: np.ndarray, video: VideoConfig) -> tuple[mujoco.MjvCamera, float]:
    """Orthographic camera over the points ``xy`` (M, 2) and its vertical extent (m)."""
    xy = np.asarray(xy, dtype=float).reshape(-1, 2)
    lo, hi = xy.min(0), xy.max(0)
    c = (lo + hi) / 2
    half = (hi - lo) / 2 + video.top_margin
    aspect = video.width / video.height
    fovy = 2.0 * max(half[1], half[0] / aspect, 1.0)
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.orthographic = 1
    cam.lookat[:] = [c[0], c[1], 0.0]
    cam.elevation = -90.0
    cam.azimuth = 90.0  # +x to the right, +y up in the image
    cam.distance = 10.0
    return cam, fovy


def set_ortho_extent(scene: mujoco.MjvScene, fovy: float) -> None:
    """Give the scene's GL cameras the vertical extent ``fovy`` (m) of an orthographic view.

    Set on the GL camera itself: MuJoCo 4.0 took the extent from the global fovy in metres,
    4.1 from ``distance * tan(fovy / 2)``; this is independent of both.
    """
    for gl_cam in scene.camera:
        gl_cam.frustum_top = 0.5 * fovy
        gl_cam.frustum_bottom = -0.5 * fovy


def project_top(xy: np.ndarray, cam: mujoco.MjvCamera, fovy: float, width: int,
                height: int) -> np.ndarray:
    """Pixel coordinates ``(col, row)`` of world points ``xy`` (M, 2) at z = 0 in a
    ``width × height`` view of the top camera ``cam`` of extent ``fovy``."""
    s = height / fovy
    c = np.asarray(cam.lookat[:2])
    xy = np.asarray(xy, dtype=float).reshape(-1, 2)
    return np.column_stack([width / 2 + (xy[:, 0] - c[0]) * s,
                            height / 2 - (xy[:, 1] - c[1]) * s])
