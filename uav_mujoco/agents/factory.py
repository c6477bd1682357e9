"""SB3 model construction from presets, and moving or freezing the shared features extractor."""

from __future__ import annotations

from typing import Any, Callable

import gymnasium as gym
import numpy as np
from stable_baselines3 import DDPG, DQN, PPO
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.noise import OrnsteinUhlenbeckActionNoise
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecEnv, VecNormalize
from torch import nn

from ..nav_env import make_env
from ..sensor import MapConfig
from .extractor import VoxelExtractor


class DDPGTwoRates(DDPG):
    """DDPG with separate actor and critic learning rates (Table II gives '1e-4 / 2e-5')."""

    def __init__(self, *args, critic_learning_rate: float | None = None, **kwargs):
        self.critic_learning_rate = critic_learning_rate
        super().__init__(*args, **kwargs)

    def _update_learning_rate(self, optimizers) -> None:
        super()._update_learning_rate(optimizers)
        if self.critic_learning_rate is not None:
            for group in self.critic.optimizer.param_groups:
                group["lr"] = self.critic_learning_rate


ALGORITHM_CLASSES: dict[str, type[BaseAlgorithm]] = {"ppo": PPO, "dqn": DQN, "ddpg": DDPGTwoRates}


def preset_env(permutation: str, preset: dict[str, Any]) -> gym.Env:
    """The env an algorithm preset trains and is evaluated on: its reward, action mode, map channels and
    ``env`` table (EnvConfig fields)."""
    channels = tuple(preset.get("map_channels", ("occupancy",)))
    return make_env(
        permutation,
        reward=preset["reward"],
        action_mode=preset["action_mode"],
        map=MapConfig(channels=channels),
        **preset.get("env", {}),
    )


def env_factory(permutation: str, preset: dict[str, Any], seed: int) -> Callable[[], gym.Env]:
    def make() -> gym.Env:
        env = preset_env(permutation, preset)
        env.reset(seed=seed)
        return gym.wrappers.RecordEpisodeStatistics(env)

    return make


def make_vec_env(
    permutation: str, preset: dict[str, Any], seed: int, n_envs: int | None = None, vec: str = "dummy"
) -> VecEnv:
    """Training envs of a permutation (VecNormalize on the reward where the preset asks, as for PPO)."""
    n = n_envs or preset["n_envs"]
    fns = [env_factory(permutation, preset, seed + 1000 * i) for i in range(n)]
    venv: VecEnv = SubprocVecEnv(fns) if vec == "subproc" and n > 1 else DummyVecEnv(fns)
    venv.seed(seed)
    if preset.get("vec_normalize"):
        # the reward only: the extractor scales the goal itself, and a per-axis running normalisation of
        # g bent the direction g/|g| it computes by a median 36 degrees within 1 m of the goal
        venv = VecNormalize(venv, norm_obs=False, norm_reward=True, gamma=preset["hyperparameters"].get("gamma", 0.99))
    return venv


def policy_kwargs(preset: dict[str, Any]) -> dict[str, Any]:
    """A fresh dict per model (SB3 keeps it by reference and DDPG adds keys to it)."""
    policy = dict(preset.get("policy", {}))
    kwargs: dict[str, Any] = {
        "features_extractor_class": VoxelExtractor,
        "net_arch": list(policy.get("net_arch", [128, 128])),
    }
    if "n_critics" in policy:
        kwargs["n_critics"] = int(policy["n_critics"])
    if "weight_decay" in preset["hyperparameters"]:
        kwargs["optimizer_kwargs"] = {"weight_decay": preset["hyperparameters"]["weight_decay"]}
    return kwargs


def build_model(
    preset: dict[str, Any], venv: VecEnv, seed: int, tensorboard_log: str | None = None, device: str = "cpu"
) -> BaseAlgorithm:
    algorithm = preset["algorithm"]
    hyper = dict(preset["hyperparameters"])
    hyper.pop("weight_decay", None)
    kwargs: dict[str, Any] = dict(
        policy_kwargs=policy_kwargs(preset), seed=seed, verbose=0, device=device, tensorboard_log=tensorboard_log
    )
    if algorithm == "ddpg":
        n_actions = int(np.prod(venv.action_space.shape or (1,)))
        kwargs["action_noise"] = OrnsteinUhlenbeckActionNoise(
            np.zeros(n_actions), preset.get("ou_sigma", 0.2) * np.ones(n_actions)
        )
    if algorithm in ("dqn", "ddpg"):
        hyper["buffer_size"] = int(hyper["buffer_size"])
        kwargs["replay_buffer_kwargs"] = {"handle_timeout_termination": True}
    for key in (
        "n_steps",
        "batch_size",
        "n_epochs",
        "train_freq",
        "gradient_steps",
        "target_update_interval",
        "learning_starts",
    ):
        if key in hyper:
            hyper[key] = int(hyper[key])
    return ALGORITHM_CLASSES[algorithm]("MultiInputPolicy", venv, **hyper, **kwargs)


def extractors(model: BaseAlgorithm) -> dict[str, nn.Module]:
    """Every copy of the features extractor in ``model`` (online and target networks)."""
    policy: Any = model.policy
    if isinstance(model, PPO):
        return {"policy": policy.features_extractor}
    if isinstance(model, DQN):
        return {"q_net": policy.q_net.features_extractor, "q_net_target": policy.q_net_target.features_extractor}
    names = ("actor", "actor_target", "critic", "critic_target")
    return {name: getattr(policy, name).features_extractor for name in names}


def freeze_extractor(model: BaseAlgorithm) -> int:
    """Stop gradients through every extractor copy; returns the number of frozen parameters."""
    count = 0
    for module in extractors(model).values():
        for p in module.parameters():
            p.requires_grad_(False)
            count += p.numel()
    return count
