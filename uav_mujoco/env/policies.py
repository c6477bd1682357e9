"""Scripted policies: an A*-path follower (the optimal-length reference flown by the env) and random."""

from __future__ import annotations

import numpy as np

from uav_mujoco.env.actions import DISCRETE, direction_index


def fly_episode(env, policy, seed: int | None = None, on_start=None, after_step=None) -> tuple[dict, float]:
    """Run one episode of ``policy(obs) -> action`` from ``env.reset(seed=seed)``; returns the last info
    and the return. ``on_start`` runs after the reset (an A* follower's ``reset``); ``after_step`` after
    ``on_start`` and after every step (a renderer grabbing frames). The one episode loop of the package."""
    obs, info = env.reset(seed=seed)
    if on_start is not None:
        on_start()
    if after_step is not None:
        after_step()
    total, done = 0.0, False
    while not done:
        obs, reward, terminated, truncated, info = env.step(policy(obs))
        total += float(reward)
        done = terminated or truncated
        if after_step is not None:
            after_step()
    return info, total


def outcome(info: dict) -> str:
    """How an episode ended, from its last info: 'success', 'static' or 'dynamic' (collision), 'timeout'."""
    if info["is_success"]:
        return "success"
    return info["collision"] if info["collision"] != "none" else "timeout"


class AStarFollower:
    """Flies the episode's A* voxel path.

    Discrete mode: each action is the next step of the path (Eq. 1 moves exactly one voxel per step,
    so the path's differences are the actions). Continuous mode: a proportional velocity command toward
    the next waypoint, which is passed once within ``reach`` m.
    """

    def __init__(self, env, reach: float = 0.15):
        self.env = env.unwrapped
        self.reach = reach
        self._waypoints: np.ndarray | None = None
        self._cells: np.ndarray | None = None
        self._next = 1

    def reset(self) -> None:
        episode = self.env.episode
        self._cells = np.asarray(episode.path)
        self._waypoints = self.env.scene.grid.centre_of(self._cells)
        self._next = 1

    def __call__(self, observation=None):
        if self._waypoints is None:
            self.reset()
        env = self.env
        position = env.data.qpos[env.scene.uav_qpos]
        if env.config.action_mode == DISCRETE:
            here = env.scene.grid.index_of(position)
            matches = np.flatnonzero(np.all(self._cells == here, axis=1))
            if len(matches):
                self._next = min(int(matches[-1]) + 1, len(self._cells) - 1)
            step = np.clip(self._cells[self._next] - here, -1, 1)
            return direction_index(step)
        while (
            self._next < len(self._waypoints) - 1
            and np.linalg.norm(self._waypoints[self._next] - position) < self.reach
        ):
            self._next += 1
        delta = self._waypoints[self._next] - position
        return np.clip(delta / env.config.action_reach, -1, 1).astype(np.float32)
