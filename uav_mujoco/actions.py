"""Action spaces: Discrete(27) Moore-neighbourhood moves (Eq. 1) or a continuous velocity command.

Discrete index a maps to the direction ``DIRECTIONS[a]`` = (dx, dy, dz) with each component in
{-1, 0, 1}: a = 9 * (dx + 1) + 3 * (dy + 1) + (dz + 1), so a = 13 is (0, 0, 0), hover. The command is
a displacement of one voxel along each non-zero axis, as Eq. 1's P_{t+1} = P_t + dP: the target is the
centre of the voxel the UAV is in, plus dP voxels, and the env flies there with the velocity servos
(see EnvConfig.position_gain). A continuous action u in [-1, 1]^3 is a velocity command u * max_speed;
out-of-range values are clipped to the box, non-finite ones raise.
"""
from __future__ import annotations

import itertools

import gymnasium as gym
import numpy as np

ACTION_MODES = ("discrete", "continuous")
DIRECTIONS = np.array(list(itertools.product((-1, 0, 1), repeat=3)), dtype=np.float64)
HOVER = 13
"""Index of (0, 0, 0): hold the centre of the current voxel."""


def direction_index(direction) -> int:
    dx, dy, dz = (int(v) for v in direction)
    return 9 * (dx + 1) + 3 * (dy + 1) + (dz + 1)


def action_space(mode: str) -> gym.Space:
    if mode == "discrete":
        return gym.spaces.Discrete(len(DIRECTIONS))
    return gym.spaces.Box(-1.0, 1.0, shape=(3,), dtype=np.float32)


def to_command(mode: str, action) -> np.ndarray:
    """Normalised velocity command in [-1, 1]^3; raises ValueError on a non-finite or invalid action."""
    if mode == "discrete":
        arr = np.asarray(action)
        if arr.size != 1 or not np.issubdtype(arr.dtype, np.integer) and not float(arr.ravel()[0]).is_integer():
            raise ValueError(f"action={action!r} is invalid: the discrete mode takes one integer in [0, 26]")
        index = int(arr.ravel()[0])
        if not 0 <= index < len(DIRECTIONS):
            raise ValueError(f"action={index} is invalid: the discrete mode takes an integer in [0, 26]")
        return DIRECTIONS[index]
    arr = np.asarray(action, dtype=np.float64).ravel()
    if arr.shape != (3,):
        raise ValueError(f"action={action!r} is invalid: the continuous mode takes 3 numbers (vx, vy, vz)")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"action={action!r} is invalid: it holds a NaN or infinity")
    return np.clip(arr, -1.0, 1.0)
