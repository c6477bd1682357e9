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


def outcome_figures(kinds, flown, optimal, returns, steps) -> dict[str, float]:
    """Rates and means over trials (episodes, or UAV-episodes of a swarm), from each trial's ``outcome``, flown
    and A*-optimal path length in m, return and steps. SPL counts a failure as 0; ``collision_rate`` is static,
    mover and UAV–UAV hits together."""
    kinds = np.asarray(kinds)
    flown_m, optimal_m = np.asarray(flown, dtype=float), np.asarray(optimal, dtype=float)
    success = kinds == "success"
    spl = np.where(success, optimal_m / np.maximum(flown_m, optimal_m), 0.0)
    ratio = flown_m[success] / optimal_m[success]
    rate = lambda kind: float(np.mean(kinds == kind))  # noqa: E731
    return dict(
        success_rate=rate("success"),
        collision_rate=round(rate("static") + rate("dynamic") + rate("uav"), 12),
        static_collision_rate=rate("static"),
        dynamic_collision_rate=rate("dynamic"),
        uav_collision_rate=rate("uav"),
        timeout_rate=rate("timeout"),
        mean_path_length=float(flown_m.mean()),
        mean_success_path_length=float(flown_m[success].mean()) if success.any() else float("nan"),
        mean_optimal_length=float(optimal_m.mean()),
        median_success_path_ratio=float(np.median(ratio)) if success.any() else float("nan"),
        spl=float(spl.mean()),
        mean_return=float(np.mean(returns)),
        mean_steps=float(np.mean(steps)),
    )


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
