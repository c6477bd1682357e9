"""A safety shield: the moves that keep clear of what the UAV's own map shows occupied.

A move of Eq. 1 by dP = (dx, dy, dz) sweeps the voxels of its bounding box, the offsets e with each
e_i in {0, dP_i}: the target voxel and, for a diagonal move, the edge and corner voxels it passes beside.
``safe_moves`` allows a move where none of those voxels is occupied in the map's occupancy window
(static obstacles and movers where they are now); hovering is always allowed. ``UavNavEnv.action_masks``
exposes the mask (the interface sb3-contrib's maskable algorithms call), and ``agents.shield`` applies
it to trained policies: a masked arg-max for the discrete modes, the nearest allowed move for snapped
waypoints, for unsnapped waypoints a filter that stops the components toward occupied neighbours, and
for velocity commands ``safe_velocity``: the command nearest to the actor's whose flight through the
step, and the stop after it, keeps the UAV's sphere clear of every voxel its map shows occupied.
Off by default: results with the shield are reported apart from pure RL.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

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


@dataclass(frozen=True)
class VelocityLimits:
    """What ``safe_velocity`` needs to know of the UAV and the step (``EnvConfig.velocity_limits``)."""

    voxel: float
    """Voxel edge in m."""
    radius: float
    """The UAV's collision radius in m."""
    speed: float
    """m/s per unit of action."""
    period: float
    """Seconds per env step."""
    max_acceleration: float
    """The actuators' force limit as an acceleration, m/s^2 per axis."""
    time_constant: float
    """The velocity servo's time constant, mass / kv, in s."""
    timestep: float
    """The physics timestep in s."""
    margin: float = 0.02
    """Clearance in m kept beyond the radius."""


SCALES = (1.0, 0.75, 0.5, 0.25)
NEAR = 2
"""Voxels on each side of the UAV's that ``safe_velocity`` checks: a step's flight and stop stay within a
voxel or so of its start."""
KEEP_AXES = np.array([k for k in itertools.product((1.0, 0.0), repeat=3) if any(k)], dtype=np.float64)
"""Which components of the command a candidate keeps, all three first."""


def flown_points(commands: np.ndarray, velocity: np.ndarray, limits: VelocityLimits) -> np.ndarray:
    """(C, K, 3) displacements from the start of the step, in m, of a UAV holding each velocity command
    (C, 3) for the step and then braking to rest, one point per physics timestep: the velocity servo as
    the implicit integrator steps it (v' = (v + h g c) / (1 + h g), g = kv / mass), its change clipped to
    the force limit, and the position advanced with v'."""
    h, g = limits.timestep, 1.0 / limits.time_constant
    substeps = max(int(round(limits.period / h)), 1)
    v = np.broadcast_to(np.asarray(velocity, dtype=np.float64), (len(commands), 3)).copy()
    p = np.zeros_like(v)
    points = []
    for k in range(2 * substeps):
        target = commands * limits.speed if k < substeps else np.zeros_like(commands)
        tracked = (v + h * g * target) / (1.0 + h * g)
        v = v + np.clip(tracked - v, -limits.max_acceleration * h, limits.max_acceleration * h)
        p = p + v * h
        points.append(p.copy())
    return np.stack(points, axis=1)


def box_distances(points: np.ndarray, occupancy: np.ndarray, voxel: float) -> np.ndarray:
    """(...,) distance in m from each point (..., 3), given relative to the centre of the window's centre
    voxel, to the nearest occupied voxel box of ``occupancy``; inf where none is."""
    centre = np.asarray(occupancy.shape) // 2
    cells = np.argwhere(occupancy) - centre
    if len(cells) == 0:
        return np.full(points.shape[:-1], np.inf)
    outside = np.abs(points[..., None, :] - cells * voxel) - voxel / 2
    return np.sqrt((np.maximum(outside, 0.0) ** 2).sum(axis=-1)).min(axis=-1)


def safe_velocity(
    u: np.ndarray, offset: np.ndarray, velocity: np.ndarray, occupancy: np.ndarray, limits: VelocityLimits
) -> np.ndarray:
    """The velocity command nearest to ``u`` whose flight keeps clear of the map's occupied voxels.

    ``offset`` is the UAV's position relative to the centre of its voxel (m), ``velocity`` its velocity
    (m/s), ``occupancy`` the map's occupancy window centred on that voxel. Candidates are ``u`` scaled by
    ``SCALES`` with every subset of its components kept, nearest to ``u`` first; a candidate is safe where
    every point of its flight through the step and the stop after it (``flown_points``) keeps the sphere
    ``margin`` clear of every occupied voxel, or, for a UAV already closer than that, no closer than it
    is. Without a safe candidate it brakes (0)."""
    u = np.asarray(u, dtype=np.float64)
    c = np.asarray(occupancy.shape) // 2
    reach = min(int(c.min()), NEAR)
    occupancy = occupancy[tuple(slice(i - reach, i + reach + 1) for i in c)]  # what a step can reach
    candidates = np.unique(np.concatenate([s * KEEP_AXES * u for s in SCALES]), axis=0)
    candidates = candidates[np.argsort(np.linalg.norm(candidates - u, axis=1), kind="stable")]
    now = float(box_distances(np.asarray(offset, dtype=np.float64), occupancy, limits.voxel))
    needed = min(limits.radius + limits.margin, now - 1e-6)
    flown = np.asarray(offset, dtype=np.float64) + flown_points(candidates, velocity, limits)
    clear = box_distances(flown, occupancy, limits.voxel).min(axis=1) >= needed
    return candidates[int(np.argmax(clear))] if clear.any() else np.zeros(3)
