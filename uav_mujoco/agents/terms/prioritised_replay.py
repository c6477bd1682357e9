"""Prioritised replay for DDPG (not in the paper): transitions replayed in proportion to their TD error.

Proportional prioritisation (Schaul et al., "Prioritized Experience Replay", ICLR 2016): transition i is
drawn with probability p_i^alpha / sum_k p_k^alpha, where p_i is its last absolute TD error plus ``EPSILON``
(a new transition gets the largest priority so far, so that each is replayed at least once soon), and its
squared TD error is weighted by (N P(i))^-beta / max_j (N P(j))^-beta to undo part of the bias this sampling
puts into the critic's fit. The collisions and the near-wall steps before them are few among the replayed
transitions and carry the largest TD errors of the critic's, so the critic fits them more often than
uniform replay does.

``PrioritisedDictReplayBuffer`` holds the priorities and draws the batches; the term
(``PrioritisedReplay``) gives DDPG's update (``algorithms/ddpg.py``) the batch's importance weights for its
critic loss and sets the drawn transitions' priorities to the mean absolute TD error of the critics after
the critic's step. Sampling over the filled part of the buffer costs one cumulative sum per batch (about
1 ms for 100k transitions).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
import torch as th
from stable_baselines3.common.buffers import DictReplayBuffer
from stable_baselines3.common.type_aliases import DictReplayBufferSamples

from uav_mujoco.agents.terms.base import TrainingTerm, hyperparameter
from uav_mujoco.errors import ConfigError

if TYPE_CHECKING:
    from uav_mujoco.agents.preset import AgentPreset

FIELDS = ("prioritised_replay", "prioritised_replay_beta")
"""Its settings: ``hyperparameters.prioritised_replay`` (alpha; DDPG; 0: uniform replay) and its beta."""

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


class PrioritisedReplay(TrainingTerm):
    """The importance weights and the priority update of the model's ``PrioritisedDictReplayBuffer``."""

    name = "prioritised_replay"

    def critic_weights(self, model: Any, batch: Any) -> th.Tensor:
        return model.replay_buffer.last_weights

    def after_critic(self, model: Any, td_errors: th.Tensor) -> None:
        buffer: PrioritisedDictReplayBuffer = model.replay_buffer
        buffer.update_priorities(buffer.last_indices, td_errors.cpu().numpy())
        model.logger.record("train/priority_max", buffer.max_priority)


def check(preset: AgentPreset) -> None:
    alpha = hyperparameter(preset, "prioritised_replay")
    if alpha == 0.0:
        return
    option = f"hyperparameters.prioritised_replay={alpha}"
    for name, value, allowed in (("collision_replay", preset.collision_replay, 0.0), ("n_envs", preset.n_envs, 1)):
        if value != allowed:
            raise ConfigError(
                f"{option} is invalid with {name}={value}: the prioritised buffer draws one env's one-step "
                f"transitions (set {name} = {allowed}, or prioritised_replay = 0)"
            )


def replay(preset: AgentPreset, kwargs: dict[str, Any]) -> dict[str, Any] | None:
    """The replay buffer's arguments where the option is on (``kwargs``: the buffer's common ones)."""
    alpha = hyperparameter(preset, "prioritised_replay")
    if alpha <= 0.0:
        return None
    kwargs = dict(kwargs, alpha=alpha, beta=hyperparameter(preset, "prioritised_replay_beta", 0.4))
    return {"replay_buffer_class": PrioritisedDictReplayBuffer, "replay_buffer_kwargs": kwargs}


def term(preset: AgentPreset) -> PrioritisedReplay | None:
    return PrioritisedReplay() if hyperparameter(preset, "prioritised_replay") > 0.0 else None
