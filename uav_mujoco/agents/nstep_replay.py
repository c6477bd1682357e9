"""n-step returns for the off-policy agents' dict observations (not in the paper).

SB3's ``NStepReplayBuffer`` sums the next n rewards into each sampled transition and bootstraps from the
observation n steps on, but only for array observations (``n_steps > 1`` with a Dict space is refused).
``NStepDictReplayBuffer`` is the same sampling on a ``DictReplayBuffer``: for each sampled index, the
discounted sum of its reward and the next ``n_steps - 1`` of the same env, cut after the first step that
ended the episode (a collision or the goal: no bootstrap) or was truncated (bootstrap from there), the
next observation of that last step, and the discount ``gamma ** k`` (k the steps summed) in the batch's
``discounts``, which SB3's DQN and TD3 updates (and ``DQNMaskMargin``) use in place of ``gamma``.
A collision then reaches the value of the moves up to n steps before it in one update instead of n.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from stable_baselines3.common.buffers import DictReplayBuffer
from stable_baselines3.common.type_aliases import DictReplayBufferSamples


class NStepDictReplayBuffer(DictReplayBuffer):
    """A ``DictReplayBuffer`` whose samples carry n-step returns (``n_steps`` >= 1; 1 is the plain buffer's
    one-step sample with ``discounts`` = gamma)."""

    def __init__(self, *args: Any, n_steps: int = 3, gamma: float = 0.99, **kwargs: Any):
        super().__init__(*args, **kwargs)
        if isinstance(n_steps, bool) or not isinstance(n_steps, int) or n_steps < 1:
            raise ValueError(f"n_steps={n_steps!r} is invalid: must be an integer >= 1")
        if not 0.0 < gamma <= 1.0:
            raise ValueError(f"gamma={gamma!r} is invalid: must be in (0, 1]")
        if self.optimize_memory_usage:
            raise ValueError("optimize_memory_usage=True is invalid with n-step returns: must be False")
        self.n_steps = n_steps
        self.gamma = float(gamma)

    def _get_samples(self, batch_inds: np.ndarray, env=None) -> DictReplayBufferSamples:  # type: ignore[override]
        env_indices = np.random.randint(0, self.n_envs, size=batch_inds.shape)
        cols = env_indices[:, None]
        # the step last written ends the stored data: cut there (as truncated) unless it ended an episode,
        # so that no sum runs on into the oldest entries the ring buffer still holds
        last = (self.pos - 1) % self.buffer_size
        kept = self.timeouts[last].copy()
        self.timeouts[last] = np.logical_or(kept, np.logical_not(self.dones[last]))
        try:
            indices = (batch_inds[:, None] + np.arange(self.n_steps)[None, :]) % self.buffer_size
            ended = np.logical_or(self.dones[indices, cols], self.timeouts[indices, cols])
            cut = np.where(ended.any(axis=1), ended.argmax(axis=1), self.n_steps - 1)
            summed = np.arange(self.n_steps)[None, :] <= cut[:, None]
            rewards = self._normalize_reward(self.rewards[indices, cols], env)
            weights = self.gamma ** np.arange(self.n_steps, dtype=np.float32)[None, :]
            returns = (rewards * weights * summed).sum(axis=1, keepdims=True).astype(np.float32)
            discounts = (self.gamma ** summed.sum(axis=1, keepdims=True)).astype(np.float32)
            ends = (batch_inds + cut) % self.buffer_size
            done = self.dones[ends, env_indices] * (1.0 - self.timeouts[ends, env_indices])
        finally:
            self.timeouts[last] = kept
        obs = self._normalize_obs({key: o[batch_inds, env_indices, :] for key, o in self.observations.items()}, env)
        next_obs = self._normalize_obs({key: o[ends, env_indices, :] for key, o in self.next_observations.items()}, env)
        assert isinstance(obs, dict) and isinstance(next_obs, dict)
        return DictReplayBufferSamples(
            observations={key: self.to_torch(o) for key, o in obs.items()},
            actions=self.to_torch(self.actions[batch_inds, env_indices]),
            next_observations={key: self.to_torch(o) for key, o in next_obs.items()},
            dones=self.to_torch(done.reshape(-1, 1)),
            rewards=self.to_torch(returns),
            discounts=self.to_torch(discounts),
        )
