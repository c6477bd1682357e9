"""A known-rule term in PPO's loss: the probability its policy gives the moves the shield would mask.

Not in the paper. The DQN's counterpart is ``mask_margin.py``: the same mask (``env.shield.safe_moves``,
read from the observed map's occupancy channel by ``mask_margin.masked_moves``), stated for a policy that
outputs probabilities instead of values. Each minibatch observation pays ``mask_cost`` times the total
probability of its masked moves, so the policy's gradient takes probability off moves into (or past) a
voxel its map shows occupied and hands it to the allowed moves in proportion to theirs; hover is never
masked, and an observation with no masked move pays nothing.

SB3's ``PPO.train`` has no hook between its loss and ``backward``, but its loss holds the entropy bonus
``-ent_coef * mean(entropy)``: ``PPOMaskCost`` hands ``train`` the policy's entropy less
``mask_cost / ent_coef`` times the masked probability, which adds ``mask_cost * mean(masked probability)``
to the loss and leaves the rest of SB3's update as it is. The logged ``train/entropy_loss`` then includes
the term; ``train/masked_probability`` logs the mean masked probability of the last epoch's minibatches.
``ent_coef`` must be > 0 (the preset refuses a cost otherwise).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch as th
from stable_baselines3 import PPO

from uav_mujoco.agents.mask_margin import masked_moves


def masked_probability(probabilities: th.Tensor, masked: th.Tensor) -> th.Tensor:
    """(B,): the probability ``probabilities`` (B, 27) gives the moves ``masked`` (B, 27) marks."""
    return (probabilities * masked.to(probabilities.dtype)).sum(dim=1)


class PPOMaskCost(PPO):
    """SB3's PPO with the masked-probability cost added to its loss where ``mask_cost`` > 0
    (``occupancy_channel``: the map channel the mask is read from). With 0 it trains as SB3's PPO."""

    def __init__(self, *args: Any, mask_cost: float = 0.0, occupancy_channel: int = 0, **kwargs: Any):
        self.mask_cost = float(mask_cost)
        self.occupancy_channel = int(occupancy_channel)
        super().__init__(*args, **kwargs)

    def train(self) -> None:
        if self.mask_cost <= 0.0:
            super().train()
            return
        policy: Any = self.policy
        evaluate, make_distribution = policy.evaluate_actions, policy._get_action_dist_from_latent
        latest: dict[str, Any] = {}
        masses: list[float] = []
        per_entropy = self.mask_cost / float(self.ent_coef)

        def keep_distribution(latent_pi: th.Tensor) -> Any:
            latest["distribution"] = make_distribution(latent_pi)
            return latest["distribution"]

        def evaluate_with_cost(obs: Any, actions: th.Tensor) -> tuple[th.Tensor, th.Tensor, th.Tensor]:
            values, log_prob, entropy = evaluate(obs, actions)
            probabilities = latest["distribution"].distribution.probs
            mass = masked_probability(probabilities, masked_moves(obs["map"], self.occupancy_channel))
            masses.append(float(mass.detach().mean()))
            return values, log_prob, entropy - per_entropy * mass

        policy._get_action_dist_from_latent, policy.evaluate_actions = keep_distribution, evaluate_with_cost
        try:
            super().train()
        finally:  # the instance attributes hid the class's methods; removing them restores those
            del policy._get_action_dist_from_latent, policy.evaluate_actions
        self.logger.record("train/masked_probability", float(np.mean(masses[-max(1, len(masses) // self.n_epochs) :])))
