"""Reference policies for evaluation tables: A* on the static map, A* re-planned on the agent's own local
map, greedy flight at the goal, and random actions.

Each is built by ``make_baseline(name, env)`` and called as ``policy(obs) -> action``; ``reset()`` is
called after every ``env.reset``. All but ``astar`` see only the observation, as an agent does.
"""

from __future__ import annotations

import numpy as np

from uav_mujoco.env.actions import DISCRETE, direction_index
from uav_mujoco.env.policies import AStarFollower
from uav_mujoco.lattice.planning import GridPlanner, connected_component

BASELINES = ("astar", "local-astar", "greedy", "random")


class GreedyPolicy:
    """Flies straight at the goal, ignoring the map (the level a map-blind agent reaches)."""

    def __init__(self, env):
        self.env = env.unwrapped

    def reset(self) -> None:
        pass

    def __call__(self, obs) -> np.ndarray | int:
        goal = np.asarray(obs["goal"], dtype=np.float64)
        cfg = self.env.config
        if cfg.action_mode == DISCRETE:
            step = np.where(np.abs(goal) > cfg.scene.voxel_size / 2, np.sign(goal), 0).astype(int)
            return direction_index(step)
        return np.clip(goal / cfg.action_reach, -1, 1).astype(np.float32)


class LocalAStarPolicy:
    """Re-plans A* every step on the observation's occupancy channel only (movers included as seen).

    The target is the goal voxel when it lies in the window, else the reachable window voxel nearest to
    the goal; the first move of the path is taken (hover when nothing is reachable)."""

    def __init__(self, env):
        self.env = env.unwrapped
        if self.env.config.action_mode != DISCRETE:
            raise ValueError("local-astar needs the discrete action mode: use action_mode='discrete'")
        self.channel = self.env.config.map.channels.index("occupancy")

    def reset(self) -> None:
        pass

    def __call__(self, obs) -> int:
        occupied = np.asarray(obs["map"][self.channel], dtype=bool)
        n = occupied.shape[0]
        centre = np.array([n // 2] * 3)
        voxel = self.env.config.scene.voxel_size
        goal = centre + np.round(np.asarray(obs["goal"], dtype=np.float64) / voxel).astype(int)
        reach = connected_component(~occupied, centre)
        cells = np.argwhere(reach)
        if len(cells) <= 1:
            return direction_index((0, 0, 0))
        target = cells[np.argmin(np.linalg.norm(cells - goal, axis=1))]
        if np.array_equal(target, centre):
            return direction_index(np.clip(goal - centre, -1, 1))
        path = GridPlanner(occupied).plan(tuple(centre), tuple(target))
        if not path or len(path) < 2:
            return direction_index((0, 0, 0))
        return direction_index(np.asarray(path[1]) - centre)


class RandomPolicy:
    """Uniform random actions from the env's action space (seeded by the episode's reset)."""

    def __init__(self, env, seed: int = 0):
        self.env = env
        self.env.action_space.seed(seed)

    def reset(self) -> None:
        pass

    def __call__(self, obs):
        return self.env.action_space.sample()


def make_baseline(name: str, env, seed: int = 0):
    """A baseline policy for ``env`` by name (one of ``BASELINES``)."""
    if name == "astar":
        return AStarFollower(env)
    if name == "local-astar":
        return LocalAStarPolicy(env)
    if name == "greedy":
        return GreedyPolicy(env)
    if name == "random":
        return RandomPolicy(env, seed)
    raise ValueError(f"baseline={name!r} is invalid: must be one of {', '.join(BASELINES)}")
