"""Compiled kernels of the episode spawn (numba): start and goal masks against the movers, and the
draw of a start-goal pair joined by an A* path at the target distance.

They draw what ``spawn``'s Python reference draws, from the same generator state
(``tests/lattice/test_kernels.py``); ``lattice.compiled.kernels`` switches.
"""

from __future__ import annotations

import numba
import numpy as np

from uav_mujoco.lattice.kernels import astar


@numba.njit(cache=True)
def spawn_masks(centres, movers, start_radius, goal_radius):
    """Which voxel centres keep ``start_radius`` (a start) and ``goal_radius`` (a goal) from every mover."""
    n = len(centres)
    start_ok = np.ones(n, dtype=np.bool_)
    goal_ok = np.ones(n, dtype=np.bool_)
    for c in range(n):
        for m in range(len(movers)):
            d0, d1, d2 = centres[c, 0] - movers[m, 0], centres[c, 1] - movers[m, 1], centres[c, 2] - movers[m, 2]
            gap = np.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
            if not gap >= start_radius:
                start_ok[c] = False
            if not gap >= goal_radius:
                goal_ok[c] = False
    return start_ok, goal_ok


@numba.njit(cache=True)
def draw_episode(cells, centres, starts, goal_ok, rng, distance, tolerance, attempts, free, offsets, costs):
    """``spawn.sample_episode``'s draws: a start from ``starts``, a goal ``distance`` +- ``tolerance`` away
    among ``goal_ok``, joined by an A* path; (start, goal, path), start -1 after ``attempts`` failures."""
    chosen = np.empty(len(centres), dtype=np.int64)
    for _ in range(attempts):
        s = starts[rng.integers(0, len(starts))]
        count = 0
        for c in range(len(centres)):
            d0, d1, d2 = centres[c, 0] - centres[s, 0], centres[c, 1] - centres[s, 1], centres[c, 2] - centres[s, 2]
            if abs(np.sqrt(d0 * d0 + d1 * d1 + d2 * d2) - distance) <= tolerance and goal_ok[c]:
                chosen[count] = c
                count += 1
        if count == 0:
            continue
        g = chosen[rng.integers(0, count)]
        path = astar(free, offsets, costs, cells[s], cells[g])
        if len(path):
            return s, g, path
    return -1, -1, np.empty((0, 3), dtype=np.int64)
