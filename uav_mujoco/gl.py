"""Offscreen OpenGL set-up and a Renderer factory that turns a missing or wrong GL backend into a clear error.

``prepare()`` runs when ``uav_mujoco`` is imported, before anything imports mujoco: it makes
``MUJOCO_GL=egl`` the default (EGL through Mesa works without a GPU or a display), and when mujoco
cannot be imported with the chosen backend (an invalid value, or a GL library that is missing), it
imports mujoco with rendering disabled instead, so that simulation and training still work, and
remembers why: ``make_renderer`` then raises RenderingUnavailable naming the backends that work.
"""

from __future__ import annotations

import os
import sys
import warnings

_failure: tuple[str, BaseException] | None = None


class RenderingUnavailable(RuntimeError):
    """Offscreen rendering cannot start with the current MUJOCO_GL."""


def prepare() -> None:
    global _failure
    os.environ.setdefault("MUJOCO_GL", "egl")
    if "mujoco" in sys.modules:
        return
    requested = os.environ["MUJOCO_GL"]
    try:
        import mujoco  # noqa: F401
    except Exception as error:  # invalid MUJOCO_GL, or its GL library is missing
        for name in [m for m in sys.modules if m == "mujoco" or m.startswith(("mujoco.", "OpenGL"))]:
            del sys.modules[name]
        os.environ["MUJOCO_GL"] = "disable"
        import mujoco  # noqa: F401

        _failure = (requested, error)
        warnings.warn(
            _message(requested, error) + " Simulation and training work; rendering is off.",
            RuntimeWarning,
            stacklevel=3,
        )


def backend() -> str:
    return _failure[0] if _failure else os.environ.get("MUJOCO_GL", "")


def make_renderer(model, height: int, width: int, max_geom: int = 10000):
    """A ``mujoco.Renderer``; raises RenderingUnavailable naming the MUJOCO_GL choices that work."""
    import mujoco

    if _failure is not None:
        raise RenderingUnavailable(_message(*_failure))
    try:
        return mujoco.Renderer(model, height, width, max_geom=max_geom)
    except ValueError as error:
        if "framebuffer" in str(error):
            raise
        raise RenderingUnavailable(_message(backend(), error)) from error
    except Exception as error:  # mujoco.FatalError, GLFW and EGL errors
        raise RenderingUnavailable(_message(backend(), error)) from error


def fast_render_flags(scene) -> None:
    """Turn off what a software renderer pays most for: shadows (about 5x), reflections and the skybox.
    Call after each ``update_scene``."""
    import mujoco

    for flag in (mujoco.mjtRndFlag.mjRND_SHADOW, mujoco.mjtRndFlag.mjRND_REFLECTION, mujoco.mjtRndFlag.mjRND_SKYBOX):
        scene.flags[flag] = 0


def _message(requested: str, error: BaseException) -> str:
    return (
        f"offscreen rendering is unavailable with MUJOCO_GL={requested!r} ({type(error).__name__}: {error}). "
        f"Choices that work without a display: MUJOCO_GL=egl (no GPU needed, through Mesa: Debian packages "
        "libegl1 libegl-mesa0 libgl1-mesa-dri libgbm1) or MUJOCO_GL=osmesa (apt-get install libosmesa6); "
        "set it before Python starts."
    )


class ModelRenderer:
    """A renderer made on first use and made again when the model changes (a new layout on a new model):
    what an env's ``render()`` needs. ``render(model, data)`` gives an RGB frame of ``camera``."""

    def __init__(self, height: int, width: int, camera: str | int):
        self.height, self.width, self.camera = height, width, camera
        self._renderer = None
        self._model = None

    def render(self, model, data):
        if self._renderer is None or self._model is not model:
            self.close()
            self._renderer = make_renderer(model, self.height, self.width)
            self._model = model
        self._renderer.update_scene(data, camera=self.camera)
        fast_render_flags(self._renderer.scene)
        return self._renderer.render()

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
            self._model = None

    def __getstate__(self) -> dict:
        """Settings only: a GL context cannot be copied (a copy makes its own on first use)."""
        return {**self.__dict__, "_renderer": None, "_model": None}
