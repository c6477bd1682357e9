"""Offscreen OpenGL: a Renderer factory that turns a missing or wrong GL backend into a clear error."""
from __future__ import annotations

import os

import mujoco

WORKING_BACKENDS = ("egl", "osmesa")


class RenderingUnavailable(RuntimeError):
    """Offscreen rendering cannot start with the current MUJOCO_GL."""


def backend() -> str:
    return os.environ.get("MUJOCO_GL", "")


def make_renderer(model: mujoco.MjModel, height: int, width: int, max_geom: int = 10000) -> mujoco.Renderer:
    """A ``mujoco.Renderer``; raises RenderingUnavailable naming the MUJOCO_GL choices that work."""
    try:
        return mujoco.Renderer(model, height, width, max_geom=max_geom)
    except ValueError as error:
        if "framebuffer" in str(error):
            raise
        raise RenderingUnavailable(_message(error)) from error
    except Exception as error:  # mujoco.FatalError, ImportError, GLFW and EGL errors
        raise RenderingUnavailable(_message(error)) from error


def _message(error: Exception) -> str:
    return (f"offscreen rendering failed with MUJOCO_GL={backend()!r} ({type(error).__name__}: {error}). "
            "Set MUJOCO_GL=egl (works without a GPU through Mesa: Debian packages libegl1 libegl-mesa0 "
            "libgl1-mesa-dri libgbm1) or MUJOCO_GL=osmesa (apt-get install libosmesa6) before Python starts "
            "or before the first 'import mujoco'; importing uav_mujoco first sets MUJOCO_GL=egl when unset.")
