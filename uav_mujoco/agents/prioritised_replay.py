"""Prioritised replay for DDPG (not in the paper): transitions replayed in proportion to their TD error.

Proportional prioritisation (Schaul et al., "Prioritized Experience Replay", ICLR 2016): transition i is
drawn with probability p_i^alpha / sum_k p_k^alpha, where p_i is its last absolute TD error plus ``EPSILON``
(a new transition gets the largest priority so far, so that each is replayed at least once soon), and its
squared TD error is weighted by (N P(i))^-beta / max_j (N P(j))^-beta to undo part of the bias this sampling
puts into the critic's fit. The collisions and the near-wall steps before them are few among the replayed
transitions and carry the largest TD errors of the critic's, so the critic fits them more often than
uniform replay does.

``PrioritisedDictReplayBuffer`` holds the priorities and draws the batches; ``train_prioritised`` is
SB3's TD3/DDPG gradient step (``TD3.train``) with the weighted critic loss and the priority update,
which ``factory.DDPGTwoRates.train`` runs when its replay buffer is this one. Sampling over the filled part
of the buffer costs one cumulative sum per batch (about 1 ms for 100k transitions).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch as th
from stable_baselines3.common.buffers import DictReplayBuffer
from stable_baselines3.common.type_aliases import DictReplayBufferSamples
from stable_baselines3.common.utils import polyak_update

EPSILON = 1e-3
"""Added to each absolute TD error, so that no transition's probability falls to 0."""


class PrioritisedDictReplayBuffer(DictReplayBuffer):
    """A ``DictReplayBuffer`` (one env) whose batches are drawn in proportion to priority ** ``alpha``; after
    each ``sample`` the drawn positions and their importance weights are in ``last_indices`` and
    ``last_weights`` for ``update_priorities``."""

    def __init__(self, *args: Any, alpha: float = 0.6, beta: float = 0.4, **kwargs: Any):
        super().__init__(*args, **kwargs)
        if not 0.0 <= alpha <= 1.0:
            raise ValueError(f"alpha={alpha!r} is invalid: must be in [0, 1] (0: uniform replay)")
        if not 0.0 <= beta <= 1.0:
            raise ValueError(f"beta={beta!r} is invalid: must be in [0, 1] (1: full importance correction)")
        if self.n_envs != 1:
            raise ValueError(f"n_envs={self.n_envs} is invalid for prioritised replay: must be 1")
        self.alpha, self.beta = float(alpha), float(beta)
        self.priorities = np.zeros(self.buffer_size, dtype=np.float64)
        self.max_priority = 1.0
        self.last_indices = np.zeros(0, dtype=np.int64)
        self.last_weights = th.zeros(0)

    def add(self, *args: Any, **kwargs: Any) -> None:
        self.priorities[self.pos] = self.max_priority
        super().add(*args, **kwargs)

    def sample(self, batch_size: int, env=None) -> DictReplayBufferSamples:  # type: ignore[override]
        filled = self.buffer_size if self.full else self.pos
        scaled = self.priorities[:filled] ** self.alpha
        probabilities = scaled / scaled.sum()
        indices = np.minimum(np.searchsorted(np.cumsum(probabilities), np.random.rand(batch_size)), filled - 1)
        weights = (filled * probabilities[indices]) ** -self.beta
        self.last_indices = indices
        self.last_weights = th.as_tensor(weights / weights.max(), dtype=th.float32, device=self.device).reshape(-1, 1)
        return self._get_samples(indices, env=env)

    def update_priorities(self, indices: np.ndarray, td_errors: np.ndarray) -> None:
        """Priorities |TD error| + ``EPSILON`` for the positions ``indices`` of the last batch."""
        priorities = np.abs(np.asarray(td_errors, dtype=np.float64)).reshape(-1) + EPSILON
        self.priorities[indices] = priorities
        self.max_priority = max(self.max_priority, float(priorities.max()))


def train_prioritised(model: Any, gradient_steps: int, batch_size: int) -> None:
    """``gradient_steps`` TD3/DDPG updates of ``model`` (a ``DDPGTwoRates`` with unshared extractors) from its
    ``PrioritisedDictReplayBuffer``: each critic's squared TD error weighted by the batch's importance
    weights, the drawn transitions' priorities set to the mean absolute TD error of the critics."""
    buffer: PrioritisedDictReplayBuffer = model.replay_buffer
    model.policy.set_training_mode(True)
    model._update_learning_rate([model.actor.optimizer, model.critic.optimizer])
    actor_losses, critic_losses = [], []
    for _ in range(gradient_steps):
        model._n_updates += 1
        batch = buffer.sample(batch_size, env=model._vec_normalize_env)
        indices, weights = buffer.last_indices, buffer.last_weights
        with th.no_grad():
            noise = batch.actions.clone().data.normal_(0, model.target_policy_noise)
            noise = noise.clamp(-model.target_noise_clip, model.target_noise_clip)
            next_actions = (model.actor_target(batch.next_observations) + noise).clamp(-1, 1)
            next_q = th.cat(model.critic_target(batch.next_observations, next_actions), dim=1)
            next_q = next_q.min(dim=1, keepdim=True)[0]
            target_q = batch.rewards + (1 - batch.dones) * model.gamma * next_q
        current = model.critic(batch.observations, batch.actions)
        errors = [q - target_q for q in current]
        critic_loss = sum((weights * e**2).mean() for e in errors)
        assert isinstance(critic_loss, th.Tensor)
        critic_losses.append(critic_loss.item())
        model.critic.optimizer.zero_grad()
        critic_loss.backward()
        model.critic.optimizer.step()
        td = th.cat([e.detach().abs() for e in errors], dim=1).mean(dim=1)
        buffer.update_priorities(indices, td.cpu().numpy())
        if model._n_updates % model.policy_delay == 0:
            actor_loss = -model.critic.q1_forward(batch.observations, model.actor(batch.observations)).mean()
            actor_losses.append(actor_loss.item())
            model.actor.optimizer.zero_grad()
            actor_loss.backward()
            model.actor.optimizer.step()
            polyak_update(model.critic.parameters(), model.critic_target.parameters(), model.tau)
            polyak_update(model.actor.parameters(), model.actor_target.parameters(), model.tau)
            polyak_update(model.critic_batch_norm_stats, model.critic_batch_norm_stats_target, 1.0)
            polyak_update(model.actor_batch_norm_stats, model.actor_batch_norm_stats_target, 1.0)
    model.logger.record("train/n_updates", model._n_updates, exclude="tensorboard")
    if actor_losses:
        model.logger.record("train/actor_loss", float(np.mean(actor_losses)))
    model.logger.record("train/critic_loss", float(np.mean(critic_losses)))
    model.logger.record("train/priority_max", buffer.max_priority)
