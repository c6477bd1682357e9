"""Access to the compiled (numba) kernels, with the Python reference as the fallback.

``grid_kernels`` (planning, regions, rasterisation, movers, spawn draws) and ``layout_kernels`` (the
layout generator) compute what the Python code beside their callers computes, drawing the same random
numbers, so results do not depend on whether numba is installed. Without numba, or with the
environment variable ``UAV_MUJOCO_PURE_PYTHON=1``, every caller runs its Python reference instead.
"""

from __future__ import annotations

import functools
import importlib
import os
from types import ModuleType


@functools.cache
def kernels(module: str = "grid_kernels") -> ModuleType | None:
    """The compiled kernels module ``uav_mujoco.<module>``, or None (no numba, or pure Python forced)."""
    if os.environ.get("UAV_MUJOCO_PURE_PYTHON", "") not in ("", "0"):
        return None
    try:
        return importlib.import_module(f".{module}", __package__)
    except ImportError:
        return None
