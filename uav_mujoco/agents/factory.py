"""SB3 model construction from agent presets (``AgentPreset``), and moving or freezing the shared features extractor."""

from __future__ import annotations

from dataclasses import asdict
from typing import Any, Callable

import gymnasium as gym
import numpy as np
from stable_baselines3 import DQN, PPO
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.noise import OrnsteinUhlenbeckActionNoise
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecEnv, VecNormalize
from torch import nn

from uav_mujoco.agents.algorithms import ALGORITHM_CLASSES
from uav_mujoco.agents.extractor import VoxelExtractor
from uav_mujoco.agents.preset import DEFAULT_CONV2_PADDING, AgentPreset, DDPGHyperparameters, PPOHyperparameters
from uav_mujoco.agents.seeds import ENV_SEED_STRIDE
from uav_mujoco.agents.terms import option_fields, replay_of, terms_of


def env_factory(permutation: str, preset: AgentPreset, seed: int) -> Callable[[], gym.Env]:
    def make() -> gym.Env:
        env = preset.make_env(permutation)
        env.reset(seed=seed)
        return gym.wrappers.RecordEpisodeStatistics(env)

    return make


def make_vec_env(
    permutation: str, preset: AgentPreset, seed: int, n_envs: int | None = None, vec: str = "dummy", uavs: int = 1
) -> VecEnv:
    """Training envs of a permutation (VecNormalize on the reward where the preset asks, as for PPO); with
    ``uavs`` > 1 one multi-UAV arena whose UAVs are the slots (``SwarmVecEnv``)."""
    venv: VecEnv
    if uavs > 1:
        from uav_mujoco.agents.swarm_vec_env import SwarmVecEnv
        from uav_mujoco.multi import MultiUavEnv

        venv = SwarmVecEnv(MultiUavEnv(preset.env_config(permutation), n_uavs=uavs), seed=seed)
    else:
        n = n_envs or preset.n_envs
        fns = [env_factory(permutation, preset, seed + ENV_SEED_STRIDE * i) for i in range(n)]
        venv = SubprocVecEnv(fns) if vec == "subproc" and n > 1 else DummyVecEnv(fns)
        venv.seed(seed)
    if preset.vec_normalize:
        # the reward only: the extractor scales the goal itself, and a per-axis running normalisation of
        # g bent the direction g/|g| it computes by a median 36 degrees within 1 m of the goal
        venv = VecNormalize(venv, norm_obs=False, norm_reward=True, gamma=preset.hyperparameters.gamma)
    return venv


def policy_kwargs(preset: AgentPreset) -> dict[str, Any]:
    """A fresh dict per model (SB3 keeps it by reference and DDPG adds keys to it)."""
    policy = preset.policy
    kwargs: dict[str, Any] = {"features_extractor_class": VoxelExtractor, "net_arch": list(policy.net_arch)}
    if preset.algorithm == "ddpg":
        kwargs["n_critics"] = policy.n_critics
    if policy.conv2_padding != DEFAULT_CONV2_PADDING:  # the default keeps SB3's kwargs
        kwargs["features_extractor_kwargs"] = {"conv2_padding": policy.conv2_padding}
    kwargs["optimizer_kwargs"] = optimizer_kwargs(preset)
    return kwargs


def optimizer_kwargs(preset: AgentPreset) -> dict[str, Any]:
    """Adam's arguments: the fused CPU kernel (one pass over all parameters, the same update as the
    per-parameter loop up to rounding),
    SB3's own defaults otherwise (PPO's eps 1e-5, which passing any ``optimizer_kwargs`` would drop),
    and the preset's weight decay (L2, as Table II's DDPG)."""
    kwargs: dict[str, Any] = {"fused": True}
    if preset.algorithm == "ppo":
        kwargs["eps"] = 1e-5
    if isinstance(preset.hyperparameters, DDPGHyperparameters):
        kwargs["weight_decay"] = preset.hyperparameters.weight_decay
    return kwargs


def hyperparameters(preset: AgentPreset) -> dict[str, Any]:
    """The preset's hyperparameters as the algorithm's constructor (or ``load``) takes them, with the
    terms of its training options (``terms=``); weight decay goes to the optimizer instead
    (``policy_kwargs``), the continued schedule to ``set_stage_schedule``, the options' own settings to
    their terms and replay buffers (``agents/terms``)."""
    hyper = asdict(preset.hyperparameters)
    hyper.pop("weight_decay", None)
    hyper.pop("gradient_steps_continued", None)
    for name in option_fields():
        hyper.pop(name, None)
    hyper["terms"] = terms_of(preset)
    return hyper


def stage_gradient_steps(preset: AgentPreset, continued: bool) -> int | None:
    """Gradient steps per ``train_freq`` of an off-policy stage (None for PPO): ``gradient_steps``, or
    ``gradient_steps_continued`` where that is set (> 0) and the stage starts from trained weights
    (``continued``: a stage after the run's first, or a first stage under ``--init-from``). DDPG from new
    weights needs its six updates per 20 env steps to learn permutation 1 in 4k steps; from a trained
    model two learned the later stages as well (docs/experiments/update-schedule.md)."""
    hyper = preset.hyperparameters
    if isinstance(hyper, PPOHyperparameters):
        return None
    later = hyper.gradient_steps_continued
    return later if continued and later > 0 else hyper.gradient_steps


def set_stage_schedule(model: BaseAlgorithm, preset: AgentPreset, continued: bool) -> int | None:
    """Give an off-policy ``model`` its stage's ``stage_gradient_steps`` (a loaded model holds its saved
    count, so this is set whichever way the model came); returns the count, None for PPO."""
    steps = stage_gradient_steps(preset, continued)
    if steps is not None:
        model.gradient_steps = steps  # type: ignore[attr-defined]
    return steps


def replay_settings(preset: AgentPreset) -> dict[str, Any]:
    """Replay-buffer arguments of the off-policy algorithms (none for PPO): the buffer of the training
    option that changes it (collision replay, prioritised replay), SB3's otherwise."""
    if preset.algorithm not in ("dqn", "ddpg"):
        return {}
    return replay_of(preset, {"handle_timeout_termination": True})


def build_model(
    preset: AgentPreset, venv: VecEnv, seed: int, tensorboard_log: str | None = None, device: str = "cpu"
) -> BaseAlgorithm:
    kwargs: dict[str, Any] = dict(
        policy_kwargs=policy_kwargs(preset), seed=seed, verbose=0, device=device, tensorboard_log=tensorboard_log
    )
    if preset.algorithm == "ddpg":
        n_actions = int(np.prod(venv.action_space.shape or (1,)))
        kwargs["action_noise"] = OrnsteinUhlenbeckActionNoise(np.zeros(n_actions), preset.ou_sigma * np.ones(n_actions))
    algorithm = ALGORITHM_CLASSES[preset.algorithm]
    return algorithm("MultiInputPolicy", venv, **hyperparameters(preset), **replay_settings(preset), **kwargs)


def load_to_continue(preset: AgentPreset, path, venv: VecEnv, seed: int) -> BaseAlgorithm:
    """A saved model's weights (and step count) under ``preset``'s hyperparameters and replay settings, and
    ``seed``.

    SB3's ``load`` restores every hyperparameter stored in the zip, so a run started from another run's
    model (``RunConfig.init_from``) would otherwise train with the source's learning rate, exploration
    schedule and update schedule whatever its own preset and ``--set`` say; and with the source's seed,
    which the loaded model gives its random generators and its envs (``set_random_seed``), so that every
    seed of a run from a committed policy would train alike."""
    algorithm = ALGORITHM_CLASSES[preset.algorithm]
    return algorithm.load(path, env=venv, device="cpu", seed=seed, **hyperparameters(preset), **replay_settings(preset))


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
