"""DDPG as the project trains it: SB3's TD3 update (DDPG is TD3 with one critic, no delay and no target
noise) with the actor's and the critic's learning rates apart (Table II: '1e-4 / 2e-5'), TD3's delayed
actor updates and target smoothing as settings, and the training options' hooks: ``actor_cost`` (taken
off the critic's value in the actor loss), ``critic_weights`` (weighted squared TD errors) and
``after_critic`` (told the TD errors)."""

from __future__ import annotations

from typing import Any

import numpy as np
import torch as th
import torch.nn.functional as F
from stable_baselines3 import DDPG
from stable_baselines3.common.utils import polyak_update

from uav_mujoco.agents.terms.base import TrainingTerm


class NavDDPG(DDPG):
    """SB3's DDPG with ``critic_learning_rate`` (None: the actor's), TD3's ``policy_delay``,
    ``target_policy_noise`` and ``target_noise_clip`` (DDPG's 1, 0, 0 by default; with ``policy.n_critics
    = 2`` that is TD3), and the hooks of ``terms``."""

    terms: tuple[TrainingTerm, ...] = ()

    def __init__(
        self,
        *args: Any,
        critic_learning_rate: float | None = None,
        policy_delay: int = 1,
        target_policy_noise: float = 0.0,
        target_noise_clip: float = 0.0,
        terms: tuple[TrainingTerm, ...] = (),
        **kwargs: Any,
    ):
        self.critic_learning_rate = critic_learning_rate
        self.terms = tuple(terms)
        super().__init__(*args, **kwargs)
        self.policy_delay = int(policy_delay)  # DDPG's constructor fixes TD3's three: set them after it
        self.target_policy_noise = float(target_policy_noise)
        self.target_noise_clip = float(target_noise_clip)

    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "terms"]

    def _update_learning_rate(self, optimizers) -> None:
        super()._update_learning_rate(optimizers)
        if self.critic_learning_rate is not None:
            for group in self.critic.optimizer.param_groups:
                group["lr"] = self.critic_learning_rate

    def train(self, gradient_steps: int, batch_size: int = 100) -> None:
        self.policy.set_training_mode(True)
        self._update_learning_rate([self.actor.optimizer, self.critic.optimizer])
        actor_losses, critic_losses = [], []
        costs: dict[str, list[float]] = {t.name: [] for t in self.terms}
        for _ in range(gradient_steps):
            self._n_updates += 1
            batch = self.replay_buffer.sample(batch_size, env=self._vec_normalize_env)  # type: ignore[union-attr]
            discounts = batch.discounts if batch.discounts is not None else self.gamma
            with th.no_grad():
                noise = batch.actions.clone().data.normal_(0, self.target_policy_noise)
                noise = noise.clamp(-self.target_noise_clip, self.target_noise_clip)
                next_actions = (self.actor_target(batch.next_observations) + noise).clamp(-1, 1)
                next_q_values = th.cat(self.critic_target(batch.next_observations, next_actions), dim=1)
                next_q_values = th.min(next_q_values, dim=1, keepdim=True)[0]
                target_q_values = batch.rewards + (1 - batch.dones) * discounts * next_q_values
            current_q_values = self.critic(batch.observations, batch.actions)
            critic_loss = self._critic_loss(batch, current_q_values, target_q_values)
            critic_losses.append(critic_loss.item())
            self.critic.optimizer.zero_grad()
            critic_loss.backward()
            self.critic.optimizer.step()
            if self.terms:
                errors = th.cat([(q - target_q_values).detach().abs() for q in current_q_values], dim=1).mean(dim=1)
                for term in self.terms:
                    term.after_critic(self, errors)
            if self._n_updates % self.policy_delay == 0:
                actions = self.actor(batch.observations)
                value = self.critic.q1_forward(batch.observations, actions)
                for term in self.terms:
                    cost = term.actor_cost(self, batch.observations, actions)
                    if cost is not None:
                        costs[term.name].append(float(cost.detach().mean()))
                        value = value - cost
                actor_loss = -value.mean()
                actor_losses.append(actor_loss.item())
                self.actor.optimizer.zero_grad()
                actor_loss.backward()
                self.actor.optimizer.step()
                polyak_update(self.critic.parameters(), self.critic_target.parameters(), self.tau)
                polyak_update(self.actor.parameters(), self.actor_target.parameters(), self.tau)
                polyak_update(self.critic_batch_norm_stats, self.critic_batch_norm_stats_target, 1.0)
                polyak_update(self.actor_batch_norm_stats, self.actor_batch_norm_stats_target, 1.0)
        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")
        if actor_losses:
            self.logger.record("train/actor_loss", float(np.mean(actor_losses)))
        self.logger.record("train/critic_loss", float(np.mean(critic_losses)))
        for name, values in costs.items():
            if values:
                self.logger.record(f"train/{name}_cost", float(np.mean(values)))

    def _critic_loss(self, batch: Any, current_q_values: tuple[th.Tensor, ...], target: th.Tensor) -> th.Tensor:
        """The sum over critics of the mean squared TD error, each transition weighted where a term gives
        weights (prioritised replay's importance weights)."""
        weights = None
        for term in self.terms:
            given = term.critic_weights(self, batch)
            weights = given if given is not None else weights
        if weights is None:
            loss = sum(F.mse_loss(q, target) for q in current_q_values)
        else:
            loss = sum((weights * (q - target) ** 2).mean() for q in current_q_values)
        assert isinstance(loss, th.Tensor)
        return loss
