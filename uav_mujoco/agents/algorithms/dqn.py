"""DQN as the project trains it: SB3's DQN update with each option's ``q_loss`` added to the TD loss."""

from __future__ import annotations

from typing import Any

import numpy as np
import torch as th
import torch.nn.functional as F
from stable_baselines3 import DQN

from uav_mujoco.agents.terms.base import TrainingTerm


class NavDQN(DQN):
    """SB3's DQN whose loss is the Huber TD loss plus the ``q_loss`` of each term of ``terms``."""

    terms: tuple[TrainingTerm, ...] = ()

    def __init__(self, *args: Any, terms: tuple[TrainingTerm, ...] = (), **kwargs: Any):
        self.terms = tuple(terms)
        super().__init__(*args, **kwargs)

    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "terms"]

    def train(self, gradient_steps: int, batch_size: int = 100) -> None:
        self.policy.set_training_mode(True)
        self._update_learning_rate(self.policy.optimizer)
        td_losses: list[float] = []
        term_losses: dict[str, list[float]] = {t.name: [] for t in self.terms}
        for _ in range(gradient_steps):
            batch = self.replay_buffer.sample(batch_size, env=self._vec_normalize_env)  # type: ignore[union-attr]
            discounts = batch.discounts if batch.discounts is not None else self.gamma
            with th.no_grad():
                next_q_values = self.q_net_target(batch.next_observations).max(dim=1)[0].reshape(-1, 1)
                target_q_values = batch.rewards + (1 - batch.dones) * discounts * next_q_values
            q_values = self.q_net(batch.observations)
            td_loss = F.smooth_l1_loss(th.gather(q_values, dim=1, index=batch.actions.long()), target_q_values)
            td_losses.append(td_loss.item())
            loss = td_loss
            for term in self.terms:
                value = term.q_loss(self, q_values, batch)
                if value is not None:
                    term_losses[term.name].append(value.item())
                    loss = loss + value
            self.policy.optimizer.zero_grad()
            loss.backward()
            th.nn.utils.clip_grad_norm_(self.policy.parameters(), self.max_grad_norm)
            self.policy.optimizer.step()
        self._n_updates += gradient_steps
        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")
        self.logger.record("train/loss", float(np.mean(td_losses)))
        for name, values in term_losses.items():
            if values:
                self.logger.record(f"train/{name}_loss", float(np.mean(values)))
