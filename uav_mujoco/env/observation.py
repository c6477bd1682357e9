"""What a UAV observes, shared by the single- and multi-UAV envs: the observation space of an EnvConfig and
one UAV's observation (local map, goal vector, optional velocity and voxel offset)."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import mujoco
import numpy as np

from uav_mujoco.env.config import EnvConfig
from uav_mujoco.env.sensor import VoxelSensor
from uav_mujoco.lattice.grid import VoxelGrid


def observation_space(config: EnvConfig) -> gym.spaces.Dict:
    """The Dict space of one UAV's observation under ``config``."""
    n = config.map.size
    bound = float(np.linalg.norm(config.scene.arena_size))
    spaces: dict[str, gym.Space] = {
        "map": gym.spaces.Box(0, 1, shape=(len(config.map.channels), n, n, n), dtype=np.uint8),
        "goal": gym.spaces.Box(-bound, bound, shape=(3,), dtype=np.float32),
    }
    if config.observe_velocity:
        speed = 2.0 * config.scene.uav.max_speed
        spaces["velocity"] = gym.spaces.Box(-speed, speed, shape=(3,), dtype=np.float32)
    if config.observe_offset:
        spaces["offset"] = gym.spaces.Box(-0.5, 0.5, shape=(3,), dtype=np.float32)
    return gym.spaces.Dict(spaces)


def observe(
    config: EnvConfig,
    sensor: VoxelSensor,
    data: mujoco.MjData,
    grid: VoxelGrid,
    goal: np.ndarray,
    position: np.ndarray,
    velocity: np.ndarray,
) -> dict[str, np.ndarray]:
    """One UAV's observation: its sensor's map now, the vector to its goal, and the optional entries."""
    obs = {"map": sensor.observe(data), "goal": (goal - position).astype(np.float32)}
    if config.observe_velocity:
        obs["velocity"] = velocity.astype(np.float32)
    if config.observe_offset:
        centre = grid.centre_of(sensor.centre_index(position))
        obs["offset"] = np.clip((position - centre) / grid.voxel, -0.5, 0.5).astype(np.float32)
    return obs


def step_info(
    scaled: dict[str, float],
    success: bool,
    collision: str,
    distance: float,
    path_length: float,
    start: np.ndarray,
    goal: np.ndarray,
    optimal_length: float,
    steps: int,
) -> dict[str, Any]:
    """The info dict of one UAV's step (or reset): scaled reward terms, outcome and path figures."""
    return {
        **scaled,
        "is_success": bool(success),
        "collision": collision,
        "distance_to_goal": distance,
        "path_length": path_length,
        "start_goal_distance": float(np.linalg.norm(goal - start)),
        "optimal_path_length": optimal_length,
        "steps": steps,
    }
