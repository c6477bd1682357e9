"""Deterministic evaluation on held-out seeds: success, collisions (static and dynamic), path length, SPL.

SPL follows Anderson et al. (2018): the mean over episodes of S_i * l_i / max(p_i, l_i), with S_i the
success flag, l_i the A*-optimal length and p_i the flown length, so failures count as 0.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields
from typing import Callable

import gymnasium as gym
import numpy as np

from uav_mujoco.agents.seeds import TRAINER_EVAL_START
from uav_mujoco.env.policies import fly_episode, outcome, outcome_figures

EVAL_SEED_BASE = TRAINER_EVAL_START
"""The trainer's evaluation episodes are seeds EVAL_SEED_BASE + i, in the validation range (``seeds``)."""


@dataclass(frozen=True)
class EvalResult:
    episodes: int
    success_rate: float
    collision_rate: float
    static_collision_rate: float
    dynamic_collision_rate: float
    timeout_rate: float
    mean_path_length: float
    """Mean flown length in m over all episodes."""
    mean_success_path_length: float
    """Mean flown length in m over successful episodes (nan when none)."""
    mean_optimal_length: float
    spl: float
    mean_return: float
    mean_steps: float
    median_success_path_ratio: float = float("nan")
    """Median over successful episodes of flown / A*-optimal length (nan when none): with the success rate it
    tells whether SPL is lost to failures or to longer paths."""

    def as_dict(self) -> dict[str, float]:
        return asdict(self)


def evaluate(
    policy: Callable[[dict], np.ndarray],
    env: gym.Env,
    episodes: int,
    seed_base: int = EVAL_SEED_BASE,
    on_episode_start: Callable[[], None] | None = None,
    infos: list[dict] | None = None,
) -> EvalResult:
    """Run ``episodes`` episodes of ``policy(obs) -> action`` on ``env`` (a TimeLimit-wrapped UavNavEnv);
    each episode's last info is appended to ``infos`` where given."""
    outcomes, flown, optimal, returns, steps = [], [], [], [], []
    for i in range(episodes):
        info, total = fly_episode(env, policy, seed_base + i, on_episode_start)
        if infos is not None:
            infos.append(info)
        outcomes.append(outcome(info))
        steps.append(info["steps"])
        flown.append(info["path_length"])
        optimal.append(info["optimal_path_length"])
        returns.append(total)
    figures = outcome_figures(outcomes, flown, optimal, returns, steps)
    return EvalResult(episodes=episodes, **{f.name: figures[f.name] for f in fields(EvalResult) if f.name in figures})


def predict_action(model, vec_normalize, obs: dict, deterministic: bool = True) -> np.ndarray:
    """An SB3 model's action for one observation (or a batch, with a leading axis), its VecNormalize
    statistics applied where it has them."""
    single = np.asarray(obs["map"]).ndim == len(model.observation_space["map"].shape)
    batch = {k: np.asarray(v)[None] for k, v in obs.items()} if single else dict(obs)
    if vec_normalize is not None:
        batch = vec_normalize.normalize_obs(batch)
    action, _ = model.predict(batch, deterministic=deterministic)
    return action[0] if single else action


def model_policy(model, vec_normalize=None) -> Callable[[dict], np.ndarray]:
    """Deterministic actions of an SB3 model for one (unbatched) observation."""
    return lambda obs: predict_action(model, vec_normalize, obs)


def flight(source, permutation: str, seed: int = 0) -> tuple:
    """(env, policy, on_start, name) for a baseline name (``baselines.BASELINES``) or a trained policy
    (``pretrained.load_policy``: a committed name, a policy folder or a zip, flown in the env it was
    trained in); ValueError names an unreadable one."""
    from uav_mujoco.agents.pretrained import load_policy
    from uav_mujoco.env.baselines import BASELINES, make_baseline
    from uav_mujoco.env.nav_env import make_env

    if str(source) in BASELINES:
        env = make_env(permutation)
        policy = make_baseline(str(source), env, seed=seed)
        return env, policy, policy.reset, str(source)
    trained = load_policy(source)
    return trained.make_env(permutation), trained.predict, None, trained.algorithm


def wilson_interval(successes: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """The Wilson score interval of a success rate (95 % for z = 1.96): valid near 0 and 1, unlike the
    normal approximation."""
    if n <= 0:
        return float("nan"), float("nan")
    p = successes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * np.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return float(max(0.0, centre - half)), float(min(1.0, centre + half))
