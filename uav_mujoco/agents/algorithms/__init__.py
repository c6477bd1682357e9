"""The three algorithms, one Stable-Baselines3 subclass each, named after the algorithm: each has one
``train()`` (SB3's update, once) that calls the hooks of the training options' terms (``agents/terms``).
A model gets its terms from ``terms=`` at construction or ``load``; a model without terms trains as
SB3's algorithm does."""

from __future__ import annotations

from stable_baselines3.common.base_class import BaseAlgorithm

from uav_mujoco.agents.algorithms.ddpg import NavDDPG
from uav_mujoco.agents.algorithms.dqn import NavDQN
from uav_mujoco.agents.algorithms.ppo import NavPPO

ALGORITHM_CLASSES: dict[str, type[BaseAlgorithm]] = {"ppo": NavPPO, "dqn": NavDQN, "ddpg": NavDDPG}

# the classes' names before they were one per algorithm (kept for one release)
PPOMaskCost, DQNMaskMargin, DDPGTwoRates = NavPPO, NavDQN, NavDDPG

__all__ = ["ALGORITHM_CLASSES", "NavDDPG", "NavDQN", "NavPPO"]
