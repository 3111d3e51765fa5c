"""Offscreen OpenGL backend: which one is active and whether it works.

The backend is chosen once, at import time, by ``atcr_mj/__init__.py``: ``MUJOCO_GL=egl``
when ``ctypes.util.find_library("EGL")`` finds a library, else ``osmesa`` when OSMesa is found,
unless the user already set ``MUJOCO_GL``. MuJoCo reads the variable when it first imports
its GL module, so it cannot be switched later in the same process: if EGL is installed but
context creation fails (no ``libgl1-mesa-dri``, no device), rerun with ``MUJOCO_GL=osmesa``.
:func:`check_gl` reports exactly that in one line.
"""

from __future__ import annotations

import ctypes.util
import os

_CHECKED: str | None = None  # None = not tried yet, "" = works, else the failure message


class RenderUnavailable(RuntimeError):
    """No usable offscreen OpenGL backend (one-line message with the fix)."""


def gl_backend() -> str:
    """The active ``MUJOCO_GL`` value (``"egl"``, ``"osmesa"``, ``"glfw"``, ...; ``""`` unset)."""
    return os.environ.get("MUJOCO_GL", "").strip().lower()


def _hint(backend: str) -> str:
    osmesa = ctypes.util.find_library("OSMesa")
    if backend == "egl":
        alt = ("rerun with MUJOCO_GL=osmesa (libOSMesa found)" if osmesa
               else "or set MUJOCO_GL=osmesa with libosmesa6")
        return f"install libegl1 and libgl1-mesa-dri, {alt}"
    if backend == "osmesa":
        return "install libosmesa6, or set MUJOCO_GL=egl with libegl1 and libgl1-mesa-dri"
    return ("set MUJOCO_GL=egl (libegl1, libgl1-mesa-dri) or MUJOCO_GL=osmesa (libosmesa6); "
            "glfw needs a display")


def check_gl() -> None:
    """Create a tiny ``mujoco.Renderer`` once; raise :class:`RenderUnavailable` if it fails.

    The result is cached for the process (a failed backend cannot be replaced in-process).
    """
    global _CHECKED
    if _CHECKED is None:
        backend = gl_backend()
        try:
            import mujoco

            model = mujoco.MjModel.from_xml_string(
                "<mujoco><worldbody><geom type='sphere' size='0.1'/></worldbody></mujoco>"
            )
            with mujoco.Renderer(model, 8, 8) as r:
                r.update_scene(mujoco.MjData(model))
                r.render()
            _CHECKED = ""
        except Exception as exc:  # noqa: BLE001 - any failure means "no backend"
            detail = " ".join(str(exc).split())[:160] or type(exc).__name__
            _CHECKED = (f"no OpenGL backend: MUJOCO_GL={backend or '(unset)'} failed "
                        f"({type(exc).__name__}: {detail}); {_hint(backend)}")
    if _CHECKED:
        raise RenderUnavailable(_CHECKED)
