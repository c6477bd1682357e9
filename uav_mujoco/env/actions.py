"""Action modes: Discrete(27) Moore-neighbourhood moves (Eq. 1), a continuous velocity command, or a
continuous waypoint move (Eq. 1 with a continuous dP).

Discrete index a maps to the direction ``DIRECTIONS[a]`` = (dx, dy, dz) with each component in
{-1, 0, 1}: a = 9 * (dx + 1) + 3 * (dy + 1) + (dz + 1), so a = 13 is (0, 0, 0), hover. As Eq. 1's
P_{t+1} = P_t + dP, the target is the centre of the voxel the UAV is in plus dP voxels; the velocity
servos fly a rest-to-rest minimum-jerk trajectory there (``moves``), so every step ends on the target
voxel centre, at rest. A continuous action u in [-1, 1]^3 is a velocity command u * max_speed held for
the step; out-of-range values are clipped to the box, non-finite or non-numeric ones raise. A waypoint
action u in [-1, 1]^3 is Eq. 1 with a continuous increment: P_{t+1} = P_t + u * voxel size, flown
rest-to-rest like a discrete move (so it needs no velocity in the observation); P_t is the UAV's position
or, with ``waypoint_origin='voxel'``, the centre of its voxel as in the discrete mode.

Each mode is a small object with the same three parts: ``space``, ``command(action)`` (the validated,
normalised command, also the unit of the step-cost reward term) and ``begin(command, position, velocity,
times)``, the step's reference (``StepReference``: position, velocity and acceleration at the ends of the
step's substeps, ``times`` in seconds from its start), which the body that flies turns into its controls
(``env/body.py``).
"""

from __future__ import annotations

import itertools
import numbers
from typing import TYPE_CHECKING, NamedTuple

import gymnasium as gym
import numpy as np

from uav_mujoco.env.moves import MoveTrajectory
from uav_mujoco.errors import ConfigError
from uav_mujoco.lattice.grid import VoxelGrid

if TYPE_CHECKING:
    from uav_mujoco.env.config import EnvConfig

DISCRETE, CONTINUOUS, WAYPOINT = "discrete", "continuous", "waypoint"
MODE_NAMES = (DISCRETE, CONTINUOUS, WAYPOINT)
DIRECTIONS = np.array(list(itertools.product((-1, 0, 1), repeat=3)), dtype=np.float64)
HOVER = 13
"""Index of (0, 0, 0): hold the centre of the current voxel."""

ALGORITHM_ACTION_MODES = {"ppo": (DISCRETE, CONTINUOUS, WAYPOINT), "dqn": (DISCRETE,), "ddpg": (CONTINUOUS, WAYPOINT)}
"""The action-mode rule: the modes each algorithm can fly, the paper's first (PPO and DQN choose among the
27 moves of Eq. 1; DDPG outputs a continuous velocity). DQN needs a discrete space, DDPG a continuous one."""
ALGORITHMS = tuple(ALGORITHM_ACTION_MODES)


def paper_action_mode(algorithm: str) -> str:
    """The action mode the paper gives ``algorithm``."""
    return ALGORITHM_ACTION_MODES[check_algorithm(algorithm)][0]


def check_algorithm(algorithm: str, field: str = "algorithm") -> str:
    if algorithm not in ALGORITHM_ACTION_MODES:
        raise ConfigError(f"{field}={algorithm!r} is invalid: must be one of {', '.join(ALGORITHMS)}")
    return algorithm


def check_action_mode(algorithm: str, mode: str, field: str = "action_mode") -> str:
    """``mode`` if ``algorithm`` can fly it; otherwise a ConfigError naming the modes it takes."""
    allowed = ALGORITHM_ACTION_MODES[check_algorithm(algorithm)]
    if mode not in allowed:
        raise ConfigError(f"{field}={mode!r} does not fit {algorithm}: it takes {' or '.join(map(repr, allowed))}")
    return mode


def direction_index(direction) -> int:
    dx, dy, dz = (int(v) for v in direction)
    return 9 * (dx + 1) + 3 * (dy + 1) + (dz + 1)


def discrete_index(action) -> int:
    """The integer in [0, 26] that ``action`` holds; ValueError for anything else (bools, floats, strings)."""
    allowed = "the discrete mode takes one integer in [0, 26] (a Python or numpy integer, 0-d or shape (1,))"
    if isinstance(action, (bool, np.bool_)):
        raise ValueError(f"action={action!r} is invalid: {allowed}, not a bool")
    if isinstance(action, numbers.Integral):
        index = int(action)
    elif isinstance(action, np.ndarray) and action.shape in ((), (1,)) and np.issubdtype(action.dtype, np.integer):
        index = int(action.reshape(()))
    else:
        raise ValueError(f"action={action!r} is invalid: {allowed}")
    if not 0 <= index < len(DIRECTIONS):
        raise ValueError(f"action={index} is invalid: {allowed}")
    return index


def continuous_vector(action) -> np.ndarray:
    """``action`` as 3 finite float64 values; ValueError for strings, bools, None, NaN or another size."""
    allowed = "the continuous and waypoint modes take 3 finite numbers in [-1, 1]"
    arr = np.asarray(action) if not isinstance(action, (str, bytes)) else None
    if (
        arr is None
        or arr.dtype == np.bool_
        or not (np.issubdtype(arr.dtype, np.integer) or np.issubdtype(arr.dtype, np.floating))
    ):
        raise ValueError(f"action={action!r} is invalid: {allowed}")
    arr = arr.astype(np.float64).ravel()
    if arr.shape != (3,):
        raise ValueError(f"action={action!r} is invalid: {allowed}; got {arr.size} values")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"action={action!r} is invalid: it holds a NaN or infinity; {allowed}")
    return arr


class StepReference(NamedTuple):
    """What a UAV is to fly in one control step, at the ends of its substeps (``times`` of ``begin``): the
    reference position (m), velocity (m/s) and acceleration (m/s²), (substeps, 3) each; a velocity command
    holds a velocity only (``position`` and ``acceleration`` None). The body that flies it turns it into its
    actuators' controls (``env/body.py``)."""

    position: np.ndarray | None
    velocity: np.ndarray
    acceleration: np.ndarray | None


class DiscreteMoves:
    """Eq. 1 moves of one voxel per step along each non-zero axis of dP, landing at rest."""

    name = DISCRETE

    def __init__(self, grid: VoxelGrid, move_time: float):
        self.space = action_space(self.name)
        self.grid = grid
        self.move_time = move_time
        self.target = np.zeros(3)

    def command(self, action) -> np.ndarray:
        return DIRECTIONS[discrete_index(action)]

    def begin(
        self, command: np.ndarray, position: np.ndarray, velocity: np.ndarray, times: np.ndarray
    ) -> StepReference:
        self.target = self.grid.centre_of(self.grid.index_of(position) + command.astype(int))
        return self._plan(position, velocity, times)

    def _plan(self, position: np.ndarray, velocity: np.ndarray, times: np.ndarray) -> StepReference:
        """The rest-to-rest minimum-jerk flight from ``position`` (at ``velocity``) to ``target``."""
        return StepReference(*MoveTrajectory(position, velocity, self.target, self.move_time).at(times))


class VelocityCommand:
    """u in [-1, 1]^3 mapped to a velocity u * max_speed, held for the whole step."""

    name = CONTINUOUS

    def __init__(self, max_speed: float):
        self.space = action_space(self.name)
        self.max_speed = max_speed

    def command(self, action) -> np.ndarray:
        return np.clip(continuous_vector(action), -1.0, 1.0)

    def begin(
        self, command: np.ndarray, position: np.ndarray, velocity: np.ndarray, times: np.ndarray
    ) -> StepReference:
        return StepReference(None, command * self.max_speed, None)


WAYPOINT_ORIGINS = ("position", "voxel")
"""Where a waypoint move starts counting: the UAV's position, or the centre of the voxel it is in."""


class WaypointMoves(DiscreteMoves):
    """u in [-1, 1]^3: a rest-to-rest move to P + u * voxel size (Eq. 1 with a continuous increment).

    P is the UAV's position (``origin='position'``), or the centre of the voxel it is in
    (``origin='voxel'``, as the discrete mode's Eq. 1): then the target depends only on what the
    observation holds (the map is aligned to that voxel), a saturated component lands exactly on the
    neighbouring voxel's centre as a discrete move does, and errors do not accumulate from step to step.
    With ``snap=True`` (voxel origin only) each component is rounded to -1, 0 or 1 first: every move then
    ends on a voxel centre, the 27 moves of the discrete mode chosen by a continuous action."""

    name = WAYPOINT

    def __init__(self, grid: VoxelGrid, move_time: float, origin: str = "position", snap: bool = False):
        super().__init__(grid, move_time)
        if origin not in WAYPOINT_ORIGINS:
            raise ValueError(f"origin={origin!r} is invalid: allowed are {', '.join(WAYPOINT_ORIGINS)}")
        if snap and origin != "voxel":
            raise ValueError("snap=True is invalid with origin='position': moves snap to voxel centres")
        self.origin, self.snap = origin, snap

    def command(self, action) -> np.ndarray:
        command = np.clip(continuous_vector(action), -1.0, 1.0)
        return np.round(command) if self.snap else command

    def begin(
        self, command: np.ndarray, position: np.ndarray, velocity: np.ndarray, times: np.ndarray
    ) -> StepReference:
        start = position if self.origin == "position" else self.grid.centre_of(self.grid.index_of(position))
        self.target = start + command * self.grid.voxel
        return self._plan(position, velocity, times)


ActionMode = DiscreteMoves | VelocityCommand | WaypointMoves


def action_space(mode: str) -> gym.Space:
    """The Gymnasium space of an action mode by name (without building its controller)."""
    if mode == DISCRETE:
        return gym.spaces.Discrete(len(DIRECTIONS))
    return gym.spaces.Box(-1.0, 1.0, shape=(3,), dtype=np.float32)


def make_action_mode(config: EnvConfig, grid: VoxelGrid) -> ActionMode:
    """The action mode of ``config.action_mode`` on ``grid``."""
    if config.action_mode == DISCRETE:
        return DiscreteMoves(grid, config.move_time)
    if config.action_mode == WAYPOINT:
        return WaypointMoves(grid, config.move_time, origin=config.waypoint_origin, snap=config.waypoint_snap)
    return VelocityCommand(config.speed_scale)
