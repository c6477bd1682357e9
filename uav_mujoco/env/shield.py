"""A safety shield: the moves that keep clear of what the UAV's own map shows occupied.

A move of Eq. 1 by dP = (dx, dy, dz) sweeps the voxels of its bounding box, the offsets e with each
e_i in {0, dP_i}: the target voxel and, for a diagonal move, the edge and corner voxels it passes beside.
``safe_moves`` allows a move where none of those voxels is occupied in the map's occupancy window
(static obstacles and movers where they are now); hovering is always allowed. ``UavNavEnv.action_masks``
exposes the mask (the interface sb3-contrib's maskable algorithms call), and ``agents.shield`` applies
it to trained policies: a masked arg-max for the discrete modes, the nearest allowed move for snapped
waypoints, and for velocity commands a filter that stops the components toward occupied neighbours.
Off by default: results with the shield are reported apart from pure RL.
"""

from __future__ import annotations

import itertools

import numpy as np

from uav_mujoco.env.actions import DIRECTIONS, HOVER, direction_index

MOVE_BOXES = tuple(
    np.array([e for e in itertools.product(*[(0, int(d)) if d else (0,) for d in direction]) if any(e)], dtype=int)
    for direction in DIRECTIONS
)
"""For each of the 27 moves, the voxel offsets its bounding box covers (the UAV's own voxel left out)."""


def safe_moves(occupancy: np.ndarray) -> np.ndarray:
    """(27,) bool: True where a move's box holds no occupied voxel of ``occupancy`` (an odd cube centred on
    the UAV's voxel). Hover is always True."""
    centre = np.asarray(occupancy.shape) // 2
    allowed = np.ones(len(DIRECTIONS), dtype=bool)
    for a, box in enumerate(MOVE_BOXES):
        if a != HOVER:
            cells = centre + box
            allowed[a] = not occupancy[cells[:, 0], cells[:, 1], cells[:, 2]].any()
    return allowed


def masked_argmax(preferences: np.ndarray, mask: np.ndarray) -> int:
    """The allowed move with the highest preference (Q-value or logit)."""
    return int(np.argmax(np.where(mask, preferences, -np.inf)))


def nearest_safe_move(u: np.ndarray, mask: np.ndarray) -> int:
    """The allowed move whose unit direction is closest to ``u`` (hover when ``u`` is 0 or nothing is)."""
    norms = np.linalg.norm(DIRECTIONS, axis=1)
    cosines = np.where(norms > 0, DIRECTIONS @ u / np.maximum(norms, 1e-9), 0.0)
    return masked_argmax(cosines, mask)


def filter_velocity(u: np.ndarray, occupancy: np.ndarray) -> np.ndarray:
    """A velocity command with no component toward an occupied face neighbour, and, where the move it
    points along is still blocked (an edge or corner voxel), only its largest component kept."""
    centre = np.asarray(occupancy.shape) // 2
    out = np.asarray(u, dtype=np.float64).copy()
    for axis in range(3):
        if out[axis] != 0:
            step = np.zeros(3, dtype=int)
            step[axis] = int(np.sign(out[axis]))
            if occupancy[tuple(centre + step)]:
                out[axis] = 0.0
    direction = np.sign(out).astype(int)
    if direction.any() and not safe_moves(occupancy)[direction_index(direction)]:
        keep = int(np.argmax(np.abs(out)))
        out = np.where(np.arange(3) == keep, out, 0.0)
    return out
