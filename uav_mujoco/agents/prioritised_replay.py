"""The replay buffer's old import path, kept for one release: saved DDPG models name their buffer class by
it (the committed DDPG among them). The option lives in ``agents/terms/prioritised_replay.py``."""

from uav_mujoco.agents.terms.prioritised_replay import PrioritisedDictReplayBuffer

__all__ = ["PrioritisedDictReplayBuffer"]
