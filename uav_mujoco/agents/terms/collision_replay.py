"""Known-rule collision transitions mixed into replay batches (not in the paper).

The env ends an episode with the collision reward when the UAV touches an obstacle, and the planners
treat every voxel the map marks occupied as a wall. So, for any stored observation with an occupied
voxel among the UAV's 26 neighbours, the transition "move into that voxel" is taken as known without
flying it: the collision reward (plus the living cost and the step cost of the move), episode over.
It is a conservative rule, not an exact one: a voxel is occupied when an obstacle meets any part of it,
and flown from states a few random moves into perm-2 and perm-6 episodes such a move collided in
67-83 % of the tries in the waypoint mode and 80-90 % in the discrete mode (``tests/agents/
test_collision_replay.py`` checks at least 60 % / 70 %); the rest grazed past an obstacle at the
voxel's far side. Start, goal and A* path are always free voxels, so no episode needs
such a move. ``CollisionReplayBuffer`` replaces a share of each sampled batch with such
transitions, built from the sampled observation's own map, so the critic (or Q-network) learns at
every update that a move into a wall ends the episode, instead of only from the few real collisions.

Which moves qualify: in the discrete mode the move index of the neighbour; in the waypoint mode from
the voxel centre, an action u whose target centre + u * voxel lies inside the neighbour, drawn uniformly
with a margin of ``margin`` voxels from the neighbour's faces. The progress term of the reward is left
out (0; a real collision ends part-way), and the revisit term too (an occupied voxel was never visited).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
import torch as th
from stable_baselines3.common.buffers import DictReplayBuffer
from stable_baselines3.common.type_aliases import DictReplayBufferSamples

from uav_mujoco.agents.terms.base import require_known_voxels
from uav_mujoco.env.actions import DIRECTIONS, HOVER
from uav_mujoco.errors import ConfigError

if TYPE_CHECKING:
    from uav_mujoco.agents.preset import AgentPreset

FIELDS = ("collision_replay",)
"""Its setting: the preset's ``collision_replay`` share (DQN, DDPG; 0: off)."""

# The 3x3x3 block around the map's centre, flattened, is in the order of the 27 moves (``actions``):
# the UAV's own voxel is at HOVER's index.


class CollisionReplayBuffer(DictReplayBuffer):
    """A DictReplayBuffer whose batches hold a share ``share`` of known-rule collision transitions."""

    def __init__(
        self,
        *args: Any,
        share: float = 0.25,
        occupancy_channel: int = 0,
        collision_reward: float = -30.0,
        time_reward: float = 0.0,
        step_reward: float = 0.0,
        discrete: bool = False,
        margin: float = 0.05,
        **kwargs: Any,
    ):
        super().__init__(*args, **kwargs)
        if not 0.0 <= share < 1.0:
            raise ValueError(f"share={share!r} is invalid: must be in [0, 1)")
        if not 0.0 <= margin < 0.5:
            raise ValueError(f"margin={margin!r} is invalid: must be in [0, 0.5)")
        self.share = float(share)
        self.occupancy_channel = int(occupancy_channel)
        self.collision_reward, self.time_reward, self.step_reward = collision_reward, time_reward, step_reward
        self.discrete = bool(discrete)
        self.margin = float(margin)
        self.directions = th.as_tensor(DIRECTIONS, dtype=th.float32)

    def _get_samples(self, batch_inds: np.ndarray, env=None) -> DictReplayBufferSamples:  # type: ignore[override]
        samples = super()._get_samples(batch_inds, env)
        if self.share <= 0.0:
            return samples
        return augment(samples, self)


def occupied_neighbours(maps: th.Tensor, channel: int) -> th.Tensor:
    """(B, 27) bool: which of the 27 voxels around the map's centre are occupied (the centre itself never)."""
    c = maps.shape[-1] // 2
    block = maps[:, channel, c - 1 : c + 2, c - 1 : c + 2, c - 1 : c + 2].reshape(len(maps), 27) > 0
    block[:, HOVER] = False
    return block


def waypoint_into(directions: th.Tensor, margin: float) -> th.Tensor:
    """(K, 3) waypoint actions whose target, from the voxel centre, lies inside the neighbour ``directions``
    (components -1, 0, 1), at least ``margin`` voxels inside its faces."""
    low, high = 0.5 + margin, 1.0
    moving = directions * (low + (high - low) * th.rand_like(directions))
    still = (0.5 - margin) * (2.0 * th.rand_like(directions) - 1.0)
    return th.where(directions != 0, moving, still)


def augment(samples: DictReplayBufferSamples, buffer: CollisionReplayBuffer) -> DictReplayBufferSamples:
    """``samples`` with a share of its rows turned into collisions with an occupied neighbour."""
    neighbours = occupied_neighbours(samples.observations["map"], buffer.occupancy_channel)
    candidates = th.nonzero(neighbours.any(dim=1)).flatten()
    count = min(len(candidates), int(round(buffer.share * len(neighbours))))
    if count == 0:
        return samples
    rows = candidates[th.randperm(len(candidates))[:count]]
    chosen = th.multinomial(neighbours[rows].float(), 1).flatten()
    directions = buffer.directions[chosen]
    actions = samples.actions.clone()
    if buffer.discrete:
        actions[rows] = chosen.to(actions.dtype).reshape(-1, *actions.shape[1:])
        command = directions
    else:
        command = waypoint_into(directions, buffer.margin)
        actions[rows] = command.to(actions.dtype)
    rewards, dones = samples.rewards.clone(), samples.dones.clone()
    reward = buffer.collision_reward + buffer.time_reward + buffer.step_reward * command.norm(dim=1)
    rewards[rows] = reward.to(rewards.dtype).reshape(-1, 1)
    dones[rows] = 1.0
    return samples._replace(actions=actions, rewards=rewards, dones=dones)


def check(preset: AgentPreset) -> None:
    share = preset.collision_replay
    if isinstance(share, bool) or not isinstance(share, (int, float)) or not 0.0 <= share < 1.0:
        raise ConfigError(f"collision_replay={share!r} is invalid: must be a number in [0, 1) (0: off)")
    if share == 0.0:
        return
    if preset.algorithm == "ppo":
        raise ConfigError("collision_replay is invalid for ppo: it has no replay buffer (dqn, ddpg only)")
    require_known_voxels(preset, f"collision_replay={share}", discrete=True)
    if preset.vec_normalize:
        raise ConfigError(f"collision_replay={share} is invalid with vec_normalize = true (rewards are raw)")


def replay(preset: AgentPreset, kwargs: dict[str, Any]) -> dict[str, Any] | None:
    """The replay buffer's arguments where the option is on (``kwargs``: the buffer's common ones)."""
    if preset.collision_replay <= 0.0:
        return None
    reward = preset.reward_config()
    kwargs = dict(
        kwargs,
        share=float(preset.collision_replay),
        occupancy_channel=preset.occupancy_channel,
        collision_reward=reward.collision,
        time_reward=reward.time,
        step_reward=reward.step,
        discrete=preset.action_mode == "discrete",
    )
    return {"replay_buffer_class": CollisionReplayBuffer, "replay_buffer_kwargs": kwargs}
