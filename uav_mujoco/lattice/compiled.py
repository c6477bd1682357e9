"""The one switch between the compiled (numba) kernels and the Python references beside their callers.

Each domain keeps its kernels beside the Python they speed up: ``lattice.kernels`` (A*, free regions,
box growth, rasterisation), ``scene.kernels`` (layout placement, mover plans and motion, the tree
refit), ``scene.layout_kernels`` (the layout generator) and ``env.kernels`` (spawn draws). They compute
what the Python code computes, drawing the same random numbers, so results do not depend on whether
numba is installed (``tests/lattice/test_kernels.py``). Without numba, or with the environment variable
``UAV_MUJOCO_PURE_PYTHON=1``, ``kernels()`` returns None and every caller runs its Python reference.
"""

from __future__ import annotations

import functools
import importlib
import os
from types import ModuleType, SimpleNamespace

GRID_KERNELS = ("uav_mujoco.lattice.kernels", "uav_mujoco.scene.kernels", "uav_mujoco.env.kernels")
"""The kernel modules ``kernels()`` joins: their functions are named apart, so one namespace holds all."""
DOMAINS = {"layout_kernels": ("uav_mujoco.scene.layout_kernels",), "grid_kernels": GRID_KERNELS}


@functools.cache
def kernels(module: str = "grid_kernels") -> ModuleType | SimpleNamespace | None:
    """The compiled kernels: ``"grid_kernels"`` (the lattice's, the scene's and the spawn's, one namespace)
    or ``"layout_kernels"``; None without numba or with pure Python forced."""
    if module not in DOMAINS:
        raise ValueError(f"kernels({module!r}): choose from {', '.join(DOMAINS)}")
    if os.environ.get("UAV_MUJOCO_PURE_PYTHON", "") not in ("", "0"):
        return None
    try:
        loaded = [importlib.import_module(name) for name in DOMAINS[module]]
    except ImportError:
        return None
    if len(loaded) == 1:
        return loaded[0]
    joined: dict = {}
    for kernel_module in loaded:
        joined.update({k: v for k, v in vars(kernel_module).items() if not k.startswith("__")})
    return SimpleNamespace(**joined)
