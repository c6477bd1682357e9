"""The replay buffer's old import path, kept for one release: saved models name their buffer class by it
(the committed shared multi-UAV DQN among them). The option lives in ``agents/terms/collision_replay.py``."""

from uav_mujoco.agents.terms.collision_replay import CollisionReplayBuffer

__all__ = ["CollisionReplayBuffer"]
