"""Start and goal sampling in a scene's free space, with clearance, distance and reachability checks."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from uav_mujoco.errors import LayoutError
from uav_mujoco.lattice.compiled import kernels
from uav_mujoco.lattice.planning import COSTS, OFFSETS, GridPlanner, erode
from uav_mujoco.scene.build import Scene

ATTEMPTS = 50


@dataclass(frozen=True)
class Episode:
    """Where one episode starts and ends, and the A*-optimal route between them."""

    start: np.ndarray
    goal: np.ndarray
    path: list[tuple[int, int, int]]
    """A* voxel path from the start voxel to the goal voxel."""
    optimal_length: float
    """Length of ``path`` in metres."""


def goal_clearance(scene_config) -> float:
    """How far a goal is drawn from every mover at the episode's start (m): a mover and the UAV just
    missing each other, plus 0.1 m."""
    return scene_config.mover_radius + scene_config.uav.collision_radius + 0.1


def spawn_candidates(scene: Scene, clearance: float) -> np.ndarray:
    """Voxels of the connected free region whose centre is at least ``clearance`` from occupied voxels."""
    v = scene.grid.voxel
    cells = max(0, math.ceil((clearance - v / 2) / v - 1e-9))
    return erode(scene.free_region, cells)


def free_point_near(scene: Scene, point, clearance: float = 0.5) -> np.ndarray:
    """The centre of the spawnable voxel (``spawn_candidates``) nearest to ``point``: a place where the
    UAV is in free space and can be seen (previews, scripted starts)."""
    free = spawn_candidates(scene, clearance)
    if not free.any():
        free = scene.free_region
    index = np.argwhere(free)
    centres = scene.grid.centre_of(index)
    return centres[int(np.argmin(np.linalg.norm(centres - np.asarray(point, dtype=float), axis=1)))]


def sample_episode(
    scene: Scene,
    rng: np.random.Generator,
    distance: float,
    tolerance: float,
    clearance: float,
    avoid=(),
    avoid_radius: float = 0.0,
    goal_avoid_radius: float = 0.0,
    planner: GridPlanner | None = None,
    apart=(),
    apart_radius: float = 0.0,
    candidates: np.ndarray | None = None,
) -> Episode:
    """Draw start and goal voxel centres ``distance`` +- ``tolerance`` apart, both with ``clearance``,
    the start at least ``avoid_radius`` and the goal ``goal_avoid_radius`` from every point of ``avoid``
    (the movers' initial positions), both at least ``apart_radius`` from every point of ``apart`` (the
    other UAVs' starts and goals), and joined by an A* path. ``candidates``: ``spawn_candidates(scene,
    clearance)`` when the caller has it already (several UAVs drawn in one scene)."""
    grid = scene.grid
    if candidates is None:
        candidates = spawn_candidates(scene, clearance)
    cells = np.argwhere(candidates)
    if not len(cells):
        raise LayoutError(f"no free voxel with spawn_clearance={clearance} m in this scene: lower it")
    centres = grid.centre_of(cells)
    movers = np.asarray(avoid, dtype=float).reshape(-1, 3)
    planner = planner or GridPlanner(scene.occupied)
    fast = kernels() if planner.compiled else None
    if fast is not None:
        start_ok, goal_ok = fast.spawn_masks(centres, movers, avoid_radius, goal_avoid_radius)
    else:
        gap = np.linalg.norm(centres[:, None, :] - movers[None, :, :], axis=2)  # (cells, movers)
        start_ok, goal_ok = np.all(gap >= avoid_radius, axis=1), np.all(gap >= goal_avoid_radius, axis=1)
    others = np.asarray(apart, dtype=float).reshape(-1, 3)
    if len(others):
        spaced = np.all(np.linalg.norm(centres[:, None, :] - others[None, :, :], axis=2) >= apart_radius, axis=1)
        start_ok, goal_ok = start_ok & spaced, goal_ok & spaced
    starts = np.flatnonzero(start_ok)
    if not len(starts):
        raise LayoutError(
            f"no start voxel {avoid_radius} m away from the movers"
            + (f" and {apart_radius} m from the other UAVs' starts and goals" if len(others) else "")
            + ": lower mover_clearance"
            + (" or uav_spacing, or fly fewer UAVs" if len(others) else "")
        )
    if fast is not None:  # the loop below, compiled: numba's Generator draws what NumPy's would
        s, g, path_array = fast.draw_episode(
            cells, centres, starts, goal_ok, rng, distance, tolerance, ATTEMPTS, planner.free, OFFSETS, COSTS
        )
        found = [(int(i), int(j), int(k)) for i, j, k in path_array.tolist()] if s >= 0 else None
    else:
        found = None
        for _ in range(ATTEMPTS):
            # starts[rng.integers(n)] draws what rng.choice(starts) draws, without its overhead
            s = int(starts[rng.integers(len(starts))])
            distance_to = np.linalg.norm(centres - centres[s], axis=1)
            goals = np.flatnonzero((np.abs(distance_to - distance) <= tolerance) & goal_ok)
            if not len(goals):
                continue
            g = int(goals[rng.integers(len(goals))])
            found = planner.plan(cells[s], cells[g])
            if found is not None:
                break
    if found is not None:
        return Episode(centres[s].copy(), centres[g].copy(), found, planner.path_length(found) * grid.voxel)
    raise LayoutError(
        f"no reachable start/goal pair {distance} +- {tolerance} m apart in {ATTEMPTS} draws: "
        "lower target_distance or raise distance_tolerance"
    )
