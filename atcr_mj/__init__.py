"""atcr-mj: a MuJoCo validation harness for disturbance-rejection trajectory tracking of
autonomous trolley collection robots (ATCR).

Data flow: ``models/`` (MJCF) → :mod:`atcr_mj.world` (MjSpec scenes) → :mod:`atcr_mj.control`
(pure numpy, batched) → :mod:`atcr_mj.engines` (kinematic, mujoco, batch) → :class:`Trace` →
:mod:`atcr_mj.metrics`, :mod:`atcr_mj.render` → :mod:`atcr_mj.cli`.

Importing the package selects the offscreen GL backend before MuJoCo is imported anywhere:
``MUJOCO_GL=egl`` unless the user set it, falling back to ``osmesa`` when no EGL library is
found (see :mod:`atcr_mj.render.gl`).
"""

from __future__ import annotations

import ctypes.util
import os

__version__ = "0.1.0"


def _select_gl() -> None:
    if "MUJOCO_GL" in os.environ:
        return
    if ctypes.util.find_library("EGL"):
        os.environ["MUJOCO_GL"] = "egl"
        os.environ.setdefault("PYOPENGL_PLATFORM", "egl")
    elif ctypes.util.find_library("OSMesa"):
        os.environ["MUJOCO_GL"] = "osmesa"
        os.environ.setdefault("PYOPENGL_PLATFORM", "osmesa")


_select_gl()
