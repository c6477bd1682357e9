"""SB3 model construction from agent presets (``AgentPreset``), and moving or freezing the shared features extractor."""

from __future__ import annotations

from dataclasses import asdict
from typing import Any, Callable

import gymnasium as gym
import numpy as np
import torch as th
import torch.nn.functional as F
from stable_baselines3 import DDPG, DQN, PPO
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.noise import OrnsteinUhlenbeckActionNoise
from stable_baselines3.common.utils import polyak_update
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecEnv, VecNormalize
from torch import nn

from uav_mujoco.agents.collision_replay import CollisionReplayBuffer
from uav_mujoco.agents.extractor import VoxelExtractor
from uav_mujoco.agents.mask_cost import PPOMaskCost
from uav_mujoco.agents.mask_margin import DQNMaskMargin
from uav_mujoco.agents.nstep_replay import NStepDictReplayBuffer
from uav_mujoco.agents.occupancy_penalty import move_end, occupied_share, path_contact, servo_end
from uav_mujoco.agents.preset import DEFAULT_CONV2_PADDING, AgentPreset, DDPGHyperparameters, PPOHyperparameters
from uav_mujoco.agents.prioritised_replay import PrioritisedDictReplayBuffer, train_prioritised
from uav_mujoco.agents.seeds import ENV_SEED_STRIDE
from uav_mujoco.agents.shield_target import shield_gap
from uav_mujoco.env.shield import VelocityLimits


class DDPGTwoRates(DDPG):
    """DDPG with separate actor and critic learning rates (Table II gives '1e-4 / 2e-5'), and optionally
    TD3's delayed actor updates and target-action smoothing (hyperparameters ``policy_delay``,
    ``target_policy_noise``, ``target_noise_clip``; with ``policy.n_critics = 2`` that is TD3).

    With ``policy_kwargs["share_features_extractor"]`` (preset ``[policy] share_extractor = true``) the
    actor and the critic share one features extractor trained by the critic loss alone, the actor reading
    its features detached, as in DrQ-v2: each gradient step then runs the extractor once on the batch
    and once (without gradients) on the next observations, instead of five times with two backward
    passes. (SB3's own sharing trains the extractor with the actor loss and still runs it five times.)

    With ``occupancy_penalty`` > 0 (not in the paper; ``occupancy_penalty.py``) the actor loss also costs
    that many reward units per unit of the action's weight on neighbour voxels the map's occupancy channel
    (index ``occupancy_channel``) marks occupied; the critic's own loss is untouched. With ``shield_target``
    > 0 (velocity commands; ``shield_target.py``) it also costs that many units per squared action unit of
    the gap between the actor's command and the velocity shield's command for it (``shield_limits``: the
    fields of ``env.shield.VelocityLimits``).
    """

    def __init__(
        self,
        *args,
        critic_learning_rate: float | None = None,
        policy_delay: int = 1,
        target_policy_noise: float = 0.0,
        target_noise_clip: float = 0.0,
        occupancy_penalty: float = 0.0,
        occupancy_channel: int = 0,
        occupancy_reach: float = 0.0,
        occupancy_sphere: float = 0.0,
        occupancy_servo: dict[str, float] | None = None,
        shield_target: float = 0.0,
        shield_limits: dict[str, float] | None = None,
        **kwargs,
    ):
        self.critic_learning_rate = critic_learning_rate
        self.occupancy_penalty = float(occupancy_penalty)  # before super().__init__, which calls _setup_model
        self.occupancy_channel = int(occupancy_channel)
        self.occupancy_reach = float(occupancy_reach)
        self.occupancy_sphere = float(occupancy_sphere)  # voxels; 0: the trilinear share
        self.occupancy_servo = occupancy_servo  # VelocityLimits' fields: the end point as the servo flies it
        self.shield_target = float(shield_target)
        self.shield_limits = shield_limits  # VelocityLimits' fields, for the shield the actor is pulled toward
        super().__init__(*args, **kwargs)
        # TD3's other two fixes, off by default (DDPG): the actor and the targets updated every
        # ``policy_delay`` critic steps, and clipped Gaussian noise on the target action
        self.policy_delay = int(policy_delay)
        self.target_policy_noise = float(target_policy_noise)
        self.target_noise_clip = float(target_noise_clip)

    def _setup_model(self) -> None:
        super()._setup_model()
        policy: Any = self.policy
        if self.occupancy_penalty > 0.0 or self.shield_target > 0.0:
            self._penalise_occupied_moves(policy.critic)
        if not policy.share_features_extractor:
            return
        shared = {id(p) for p in policy.actor.features_extractor.parameters()}
        make = policy.optimizer_class
        lr = self.lr_schedule(1)
        actor_params = [p for p in policy.actor.parameters() if id(p) not in shared]
        policy.actor.optimizer = make(actor_params, lr=lr, **policy.optimizer_kwargs)
        policy.critic.optimizer = make(list(policy.critic.parameters()), lr=lr, **policy.optimizer_kwargs)
        online, target, seen = [], [], set()
        for net, net_target in ((policy.critic, policy.critic_target), (policy.actor, policy.actor_target)):
            for p, q in zip(net.parameters(), net_target.parameters()):
                if id(p) not in seen:
                    seen.add(id(p))
                    online.append(p)
                    target.append(q)
        self._soft_pairs = (online, target)

    def _penalise_occupied_moves(self, critic: Any) -> None:
        """The actor loss reads ``critic.q1_forward`` (SB3's TD3, and nothing else does): from here on it
        returns the critic's value minus the occupancy penalty and the shield-target term."""
        q1 = type(critic).q1_forward.__get__(critic)
        scale, channel, reach = self.occupancy_penalty, self.occupancy_channel, self.occupancy_reach
        sphere, servo = self.occupancy_sphere, self.occupancy_servo
        pull = self.shield_target
        limits = VelocityLimits(**self.shield_limits) if pull > 0.0 and self.shield_limits else None

        def penalised(observations, actions):
            value = q1(observations, actions)
            if limits is not None:
                gap = shield_gap(observations, actions, channel, limits)
                if hasattr(self, "_logger"):
                    self.logger.record("train/shield_gap", float(gap.detach().mean()))
                value = value - pull * gap.unsqueeze(1)
            if scale == 0.0:
                return value
            if sphere > 0.0:
                share = path_contact(observations, actions, reach, channel, sphere)
            elif servo:
                share = occupied_share(observations["map"], servo_end(observations, actions, servo), channel)
            else:
                share = occupied_share(observations["map"], move_end(observations, actions, reach), channel)
            if hasattr(self, "_logger"):  # set by learn(); a loaded model may be queried before
                self.logger.record("train/occupied_share", float(share.detach().mean()))
            return value - scale * share.unsqueeze(1)

        critic.q1_forward = penalised

    def train(self, gradient_steps: int, batch_size: int = 100) -> None:
        policy: Any = self.policy
        if isinstance(self.replay_buffer, PrioritisedDictReplayBuffer):  # the preset refuses a shared extractor
            train_prioritised(self, gradient_steps, batch_size)
            return
        if not policy.share_features_extractor:
            super().train(gradient_steps, batch_size)
            return
        policy.set_training_mode(True)
        self._update_learning_rate([self.actor.optimizer, self.critic.optimizer])
        actor, critic, actor_target, critic_target = self.actor, self.critic, self.actor_target, self.critic_target
        actor_losses, critic_losses = [], []
        for _ in range(gradient_steps):
            self._n_updates += 1
            batch = self.replay_buffer.sample(batch_size, env=self._vec_normalize_env)  # type: ignore[union-attr]
            with th.no_grad():
                next_features = actor_target.extract_features(batch.next_observations, actor_target.features_extractor)
                noise = batch.actions.clone().data.normal_(0, self.target_policy_noise)
                noise = noise.clamp(-self.target_noise_clip, self.target_noise_clip)
                next_actions = (actor_target.mu(next_features) + noise).clamp(-1, 1)
                next_in = th.cat([next_features, next_actions], dim=1)
                next_q = th.cat([q(next_in) for q in critic_target.q_networks], dim=1).min(dim=1, keepdim=True)[0]
                discount = batch.discounts if batch.discounts is not None else self.gamma  # n-step replay
                target_q = batch.rewards + (1 - batch.dones) * discount * next_q
            features = actor.extract_features(batch.observations, actor.features_extractor)
            current_in = th.cat([features, batch.actions], dim=1)
            critic_loss = sum(F.mse_loss(q(current_in), target_q) for q in critic.q_networks)
            assert isinstance(critic_loss, th.Tensor)
            critic_losses.append(critic_loss.item())
            critic.optimizer.zero_grad()
            critic_loss.backward()
            critic.optimizer.step()
            if self._n_updates % self.policy_delay == 0:
                detached = features.detach()
                actor_loss = -critic.q_networks[0](th.cat([detached, actor.mu(detached)], dim=1)).mean()
                actor_losses.append(actor_loss.item())
                actor.optimizer.zero_grad()
                actor_loss.backward()
                actor.optimizer.step()
                polyak_update(*self._soft_pairs, self.tau)
        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")
        if actor_losses:
            self.logger.record("train/actor_loss", float(np.mean(actor_losses)))
        self.logger.record("train/critic_loss", float(np.mean(critic_losses)))

    def _update_learning_rate(self, optimizers) -> None:
        super()._update_learning_rate(optimizers)
        if self.critic_learning_rate is not None:
            for group in self.critic.optimizer.param_groups:
                group["lr"] = self.critic_learning_rate


ALGORITHM_CLASSES: dict[str, type[BaseAlgorithm]] = {"ppo": PPOMaskCost, "dqn": DQNMaskMargin, "ddpg": DDPGTwoRates}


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
    if policy.share_extractor:
        kwargs["share_features_extractor"] = True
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
    """The preset's hyperparameters as the algorithm's constructor (or ``load``) takes them; weight decay
    goes to the optimizer instead (``policy_kwargs``), the continued schedule to ``set_stage_schedule``."""
    hyper = asdict(preset.hyperparameters)
    hyper.pop("weight_decay", None)
    hyper.pop("gradient_steps_continued", None)
    for name in ("n_step_returns", "prioritised_replay", "prioritised_replay_beta"):
        hyper.pop(name, None)  # the replay buffer's (replay_settings)
    sphere, servo = hyper.pop("occupancy_sphere", 0.0), hyper.pop("occupancy_servo", 0)
    if hyper.get("occupancy_penalty", 0.0) > 0.0:
        hyper["occupancy_channel"] = preset.occupancy_channel
        if preset.action_mode == "continuous":
            hyper["occupancy_reach"] = preset.occupancy_reach
        if sphere > 0.0:
            hyper["occupancy_sphere"] = preset.occupancy_sphere_voxels
        if servo:
            hyper["occupancy_servo"] = asdict(preset.env_config("perm1").velocity_limits)
    if any(hyper.get(name, 0.0) > 0.0 for name in ("shield_target", "mask_margin", "mask_cost")):
        hyper["occupancy_channel"] = preset.occupancy_channel
    margin = hyper.pop("shield_target_margin", 0.0)
    if hyper.get("shield_target", 0.0) > 0.0:
        hyper["shield_limits"] = asdict(preset.env_config("perm1").velocity_limits)
        if margin > 0.0:
            hyper["shield_limits"]["margin"] = margin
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
    """Replay-buffer arguments of the off-policy algorithms (none for PPO); with ``n_step_returns`` above 1
    the n-step buffer, with a preset's ``collision_replay`` share above 0 the buffer that mixes in
    known-rule collisions."""
    if preset.algorithm not in ("dqn", "ddpg"):
        return {}
    kwargs: dict[str, Any] = {"handle_timeout_termination": True}
    steps = getattr(preset.hyperparameters, "n_step_returns", 1)
    if steps > 1:  # the preset refuses it beside collision_replay
        kwargs.update(n_steps=steps, gamma=preset.hyperparameters.gamma)
        return {"replay_buffer_class": NStepDictReplayBuffer, "replay_buffer_kwargs": kwargs}
    alpha = getattr(preset.hyperparameters, "prioritised_replay", 0.0)
    if alpha > 0.0:  # the preset refuses it beside collision_replay
        kwargs.update(alpha=alpha, beta=preset.hyperparameters.prioritised_replay_beta)  # type: ignore[union-attr]
        return {"replay_buffer_class": PrioritisedDictReplayBuffer, "replay_buffer_kwargs": kwargs}
    if preset.collision_replay <= 0.0:
        return {"replay_buffer_kwargs": kwargs}
    reward = preset.reward_config()
    kwargs.update(
        share=float(preset.collision_replay),
        occupancy_channel=preset.occupancy_channel,
        collision_reward=reward.collision,
        time_reward=reward.time,
        step_reward=reward.step,
        discrete=preset.action_mode == "discrete",
    )
    return {"replay_buffer_class": CollisionReplayBuffer, "replay_buffer_kwargs": kwargs}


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
