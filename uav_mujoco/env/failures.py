"""Why an episode failed: each collision or timeout sorted into a class a change can be judged by.

``FailureRecorder`` wraps a (TimeLimit-wrapped) ``UavNavEnv``; at the end of a failed episode its last
``info`` holds ``"failure"``, one of ``FAILURE_CLASSES``:

- ``static_mapped``: a static hit where the step's intended end voxel was occupied in the map the agent
  saw before the step (it flew into what its map showed);
- ``static_grazing``: the end voxel was free but the voxel of the contact point was occupied in that map
  (an edge or a corner clipped on the way);
- ``static_unmapped``: the contact point's voxel was free (or outside) in that map;
- ``mover_approaching`` / ``uav_approaching``: a mover hit, by which of the two closed the gap more during
  the step (their displacements along the line between them);
- ``timeout_stuck``: the UAV ended fewer than half of the episode's last half of steps in a new voxel;
- ``timeout_looping``: it kept moving, between voxels it had been in (the revisits are the loop).

The intended end voxel is the one Eq. 1 names for a discrete move, the waypoint for a waypoint move, and
start + command x speed x period for a velocity command. The map is the ``occupancy`` layer of the
observation before the step (static obstacles and movers), rebuilt by the sensor whatever channels the
policy reads, so every policy and baseline is judged on the same map.

The classes read one UAV through a ``Flight`` (its config, sensor, geom, the grid and the MuJoCo state),
so the multi-UAV env's recorder (``uav_mujoco.multi.failures``) sorts each UAV's failure by the same rules.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np

from uav_mujoco.env.actions import CONTINUOUS, DIRECTIONS, DISCRETE, continuous_vector, discrete_index
from uav_mujoco.env.physics import uav_contacts

FAILURE_CLASSES = (
    "static_mapped",
    "static_grazing",
    "static_unmapped",
    "mover_approaching",
    "uav_approaching",
    "timeout_stuck",
    "timeout_looping",
)


@dataclass(frozen=True)
class Flight:
    """What the classes read of one UAV."""

    config: Any
    """Its EnvConfig (action mode, speed, period, waypoint settings)."""
    sensor: Any
    """Its VoxelSensor."""
    grid: Any
    data: Any
    model: Any
    uav_geom: int
    mover_mocap: np.ndarray
    """The movers' mocap indices."""
    contacts: list[tuple[int, np.ndarray]] | None = None
    """The UAV's contacts when it hit (``uav_contacts``), where they are no longer in ``data``; None: read
    them from ``data``."""


def flight_of(nav: Any) -> Flight:
    """The ``Flight`` of a single-UAV env's UAV."""
    scene = nav.scene
    return Flight(nav.config, nav.sensor, scene.grid, nav.data, scene.model, scene.uav_geom, scene.mover_mocap)


def map_before(flight: Flight) -> tuple[np.ndarray, np.ndarray]:
    """(window origin index, occupancy layer) of the UAV's map now, the sensor untouched."""
    first, occupancy, _ = flight.sensor.window(flight.data)
    return first, occupancy


def movers_now(flight: Flight) -> np.ndarray | None:
    return flight.data.mocap_pos[flight.mover_mocap].copy() if len(flight.mover_mocap) else None


class FailureRecorder(gym.Wrapper):
    """Adds ``info["failure"]`` (a ``FAILURE_CLASSES`` name) to the last info of a failed episode."""

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        nav = self.env.unwrapped
        self._voxels = [tuple(int(v) for v in nav.sensor.centre_index(nav.position))]
        return obs, info

    def step(self, action) -> tuple[Any, Any, bool, bool, dict]:
        nav: Any = self.env.unwrapped
        flight = flight_of(nav)
        start = nav.position
        first, occupancy = map_before(flight)
        end = intended_end(flight, action, start)
        movers = movers_now(flight)
        obs, reward, terminated, truncated, info = self.env.step(action)
        self._voxels.append(tuple(int(v) for v in nav.sensor.centre_index(nav.position)))
        if info["collision"] == "static":
            info = {**info, "failure": static_class(flight, nav.position, occupancy, first, end)}
        elif info["collision"] == "dynamic":
            info = {**info, "failure": mover_class(flight, nav.position, start, movers)}
        elif truncated and not info["is_success"]:
            info = {**info, "failure": timeout_class(self._voxels)}
        return obs, reward, terminated, truncated, info


def intended_end(flight: Flight, action, start: np.ndarray) -> np.ndarray:
    """Where the step's action asks the UAV to end (m, world)."""
    cfg, grid = flight.config, flight.grid
    centre = grid.centre_of(flight.sensor.centre_index(start))
    if cfg.action_mode == DISCRETE:
        return centre + DIRECTIONS[discrete_index(action)] * grid.voxel
    u = np.clip(continuous_vector(action), -1.0, 1.0)
    if cfg.action_mode == CONTINUOUS:
        return start + u * cfg.speed_scale * cfg.period
    if cfg.waypoint_snap:
        u = np.round(u)
    origin = centre if cfg.waypoint_origin == "voxel" else start
    return origin + u * grid.voxel


def _occupied(occupancy: np.ndarray, first: np.ndarray, grid, point: np.ndarray) -> bool:
    """Whether the voxel holding ``point`` is occupied in the window ``occupancy`` starting at ``first``."""
    local = grid.index_of(point) - first
    if (local < 0).any() or (local >= np.asarray(occupancy.shape)).any():
        return False
    return bool(occupancy[tuple(local)])


def _uav_contacts(flight: Flight) -> list[tuple[int, np.ndarray]]:
    return flight.contacts if flight.contacts is not None else uav_contacts(flight.data, flight.uav_geom)


def static_class(
    flight: Flight, position: np.ndarray, occupancy: np.ndarray, first: np.ndarray, end: np.ndarray
) -> str:
    """The class of a static hit at ``position`` (where the UAV was when it hit), judged on the map
    (``occupancy`` from window index ``first``) it saw before the step whose intended end was ``end``."""
    grid = flight.grid
    if _occupied(occupancy, first, grid, end):
        return "static_mapped"
    for _, point in _uav_contacts(flight):
        # a contact point lies on the obstacle's surface: step a quarter voxel past it, into the obstacle
        beyond = point + 0.25 * grid.voxel * (point - position) / max(np.linalg.norm(point - position), 1e-9)
        if _occupied(occupancy, first, grid, point) or _occupied(occupancy, first, grid, beyond):
            return "static_grazing"
    return "static_unmapped"


def mover_class(flight: Flight, position: np.ndarray, start: np.ndarray, movers_before: np.ndarray | None) -> str:
    """Which of the UAV (from ``start`` to ``position`` in the step) and the mover it hit closed the gap
    between them more during the step."""
    data, model = flight.data, flight.model
    uav_move = position - start
    for other, _ in _uav_contacts(flight):
        mocap = int(model.body_mocapid[model.geom_bodyid[other]])
        if mocap < 0 or movers_before is None:
            continue
        slot = list(flight.mover_mocap).index(mocap)
        mover_now = data.mocap_pos[mocap]
        line = position - mover_now
        line = line / max(np.linalg.norm(line), 1e-9)
        mover_closing = float(np.dot(mover_now - movers_before[slot], line))
        uav_closing = float(-np.dot(uav_move, line))
        return "mover_approaching" if mover_closing >= uav_closing else "uav_approaching"
    return "uav_approaching"


def timeout_class(voxels: list[tuple[int, ...]]) -> str:
    """``voxels``: the UAV's voxel after the reset and after every step."""
    steps = len(voxels) - 1
    tail = voxels[len(voxels) - max(1, steps // 2) - 1 :]
    moved = sum(a != b for a, b in zip(tail, tail[1:]))
    return "timeout_stuck" if moved < 0.5 * (len(tail) - 1) else "timeout_looping"


def count_classes(found: list[str | None], classes: tuple[str, ...] = FAILURE_CLASSES) -> dict[str, int]:
    """How often each of ``classes`` is in ``found`` (every class listed, 0 where none; None: no failure)."""
    counts = Counter(found)
    return {name: int(counts.get(name, 0)) for name in classes}


def count_failures(infos: list[dict]) -> dict[str, int]:
    """Episodes per failure class (every class listed, 0 where none) from the episodes' last infos."""
    return count_classes([info.get("failure") for info in infos])
