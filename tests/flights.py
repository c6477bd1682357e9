"""Flights built to end a known way, shared by the env tests."""

import numpy as np


def facing_a_wall(env) -> np.ndarray:
    """Put the UAV of a perm-2 ``env`` (reset) 1 m in front of a wall; returns the direction (one axis, +1)
    that flies it into the wall along the wall's thin axis."""
    nav = env.unwrapped
    wall = next(n for n, k in nav.scene.elements.items() if k == "wall")
    g = nav.scene.model.geom(wall)
    axis = int(np.argmin(g.size[:2]))
    start = g.pos.copy()
    start[2] = min(1.0, 2 * g.size[2] - 0.3)
    start[axis] -= g.size[axis] + 1.0
    nav.place_uav(start)
    direction = np.zeros(3, dtype=int)
    direction[axis] = 1
    return direction


STILL_MOVER = dict(kind="empty", n_movers=1, mover_speed_range=(1e-3, 1e-3))
"""SceneConfig fields of an empty arena with one mover that barely moves."""


def facing_a_mover(env) -> np.ndarray:
    """Put the UAV of a reset ``env`` (a ``STILL_MOVER`` scene) 1.2 m beside its mover; returns the move
    (a direction of -1, 0, 1 per axis) that flies it into the mover."""
    nav = env.unwrapped
    mover = nav.data.mocap_pos[nav.scene.mover_mocap[0]].copy()
    start = mover - np.array([1.2, 0, 0])
    if start[0] < nav.scene.grid.lo[0] + 0.5:
        start = mover + np.array([1.2, 0, 0])
    nav.place_uav(start)
    return np.sign(mover - start) * (np.abs(mover - start) > 0.05)
