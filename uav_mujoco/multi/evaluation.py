"""Per-UAV figures of a swarm: every UAV of every episode is one trial (success, static / mover / UAV–UAV
collision, timeout, SPL), the same episodes for every policy (episode i is seed ``seed_start + i``)."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any, Callable

import numpy as np

from uav_mujoco.env.policies import outcome_figures
from uav_mujoco.multi.failures import SwarmFailures
from uav_mujoco.multi.parallel_env import MultiUavEnv, stack_observations

Act = Callable[[dict[str, dict[str, np.ndarray]]], dict[str, Any]]
"""A swarm policy: the observations of the agents still flying -> an action for each."""


@dataclass(frozen=True)
class SwarmResult:
    n_uavs: int
    episodes: int
    uav_episodes: int
    """Trials: episodes x UAVs (the UAVs of one episode are not independent of each other)."""
    success_rate: float
    collision_rate: float
    """Static, mover and UAV–UAV collisions together."""
    static_collision_rate: float
    dynamic_collision_rate: float
    """Hits of scripted movers."""
    uav_collision_rate: float
    """UAV–UAV collisions (each UAV of a colliding pair counts)."""
    timeout_rate: float
    mean_path_length: float
    mean_success_path_length: float
    """Mean flown length in m over successful UAVs (nan when none)."""
    mean_optimal_length: float
    spl: float
    mean_return: float
    """Mean return of a UAV's episode."""
    mean_steps: float
    median_success_path_ratio: float = float("nan")
    """Median over successful UAVs of flown / A*-optimal length (nan when none)."""

    def as_dict(self) -> dict[str, float]:
        return asdict(self)


def shared_policy(predict: Callable[[dict[str, np.ndarray]], np.ndarray]) -> Act:
    """A swarm policy from one policy's batched ``predict``: every flying UAV's observation in one batch
    (parameter sharing)."""

    def act(observations: dict[str, dict[str, np.ndarray]]) -> dict[str, Any]:
        names = list(observations)
        actions = predict(stack_observations(observations, names))
        return {n: actions[i] for i, n in enumerate(names)}

    return act


def per_uav(policy: Callable[[dict[str, np.ndarray]], Any]) -> Act:
    """A swarm policy that calls a one-observation policy (a baseline) for each UAV in turn."""
    return lambda observations: {name: policy(obs) for name, obs in observations.items()}


def evaluate_swarm(
    act: Act, env: MultiUavEnv, episodes: int, seed_start: int, failures: list[str | None] | None = None
) -> SwarmResult:
    """Fly ``episodes`` episodes of ``act`` in ``env`` and count every UAV's outcome. With a list
    ``failures``, append each UAV-episode's failure class to it (``multi.failures``; None: no failure)."""
    recorder = SwarmFailures(env) if failures is not None else None
    outcomes: list[str] = []
    flown: list[float] = []
    optimal: list[float] = []
    steps: list[int] = []
    returns: list[float] = []
    for e in range(episodes):
        observations, infos = env.reset(seed=seed_start + e)
        last = dict(infos)
        total = dict.fromkeys(env.possible_agents, 0.0)
        if recorder is not None:
            recorder.reset()
        while env.agents:
            actions = act({a: observations[a] for a in env.agents})
            if recorder is not None:
                recorder.before(actions)
            observations, rewards, _, _, infos = env.step(actions)
            if recorder is not None:
                recorder.after(infos)
            last.update(infos)
            for name, reward in rewards.items():
                total[name] += float(reward)
        outcomes += env.outcomes
        if recorder is not None and failures is not None:
            failures += [recorder.classes.get(name) for name in env.possible_agents]
        for name in env.possible_agents:
            returns.append(total[name])
            flown.append(last[name]["path_length"])
            optimal.append(last[name]["optimal_path_length"])
            steps.append(last[name]["steps"])
    figures = outcome_figures(outcomes, flown, optimal, returns, steps)
    return SwarmResult(n_uavs=env.n_uavs, episodes=episodes, uav_episodes=len(outcomes), **figures)
