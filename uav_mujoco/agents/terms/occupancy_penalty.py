"""A known-rule term in DDPG's actor loss: the share of its move aimed at voxels its map marks occupied.

Not in the paper. Measured on the DDPG policy trained without it (the `revisited`-channel recipe's seed 0,
unseen seeds 5,000,000 + i, moves snapped to voxel centres): 8 of its 12 perm-2 static collisions and 16
of 18 in perm 6 were moves whose target voxel its own map marked occupied, though the 27 voxels around
the UAV reach its heads as raw bits. The actor learns only through the critic's gradient, and a critic
that has seen few collisions is smooth where the true value drops off a cliff.

In the waypoint mode with the voxel origin, a saturated action component moves one voxel along its axis;
``occupied_share`` spreads an action u over the 27 neighbour moves with trilinear weights (per axis
max(0, -u), 1 - |u|, max(0, u) for the moves -1, 0, +1; weight 1 on the lattice point a snapped move
rounds to when u lies on it) and sums the weights of the occupied ones. For continuous velocity commands
(with ``observe_offset``, so that the actor knows where in its voxel it is) the point spread is where the
command would end the step if flown at its speed from the UAV's offset, ``move_end``: offset + u times the
voxels one action unit moves in a step (``EnvConfig.action_reach`` / voxel); a point off the voxel centre
toward an occupied neighbour then weighs on it, which is the grazing a continuous UAV does. The term
(``OccupancyPenalty``) subtracts ``occupancy_penalty`` times it from the critic's value in DDPG's actor loss
only, so the critic still learns the environment's returns and the actor is pushed, with a direct
gradient, off moves into walls.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import torch as th

from uav_mujoco.agents.terms.base import TrainingTerm, hyperparameter, require_known_voxels, require_occupancy_channel
from uav_mujoco.agents.terms.collision_replay import occupied_neighbours
from uav_mujoco.env.actions import CONTINUOUS
from uav_mujoco.errors import ConfigError

if TYPE_CHECKING:
    from uav_mujoco.agents.preset import AgentPreset


def axis_weights(u: th.Tensor) -> th.Tensor:
    """(B, 3, 3): for each of an action's three components, its weights on the moves -1, 0, +1."""
    return th.stack([th.relu(-u), 1.0 - u.abs(), th.relu(u)], dim=-1)


def occupied_share(maps: th.Tensor, actions: th.Tensor, channel: int) -> th.Tensor:
    """(B,) in [0, 1]: trilinear weight of ``actions`` (B, 3) in [-1, 1] on occupied neighbour voxels of
    ``maps`` (B, C, n, n, n), channel ``channel`` (the UAV's own voxel never counts)."""
    occupied = occupied_neighbours(maps, channel).reshape(-1, 3, 3, 3).to(actions.dtype)
    w = axis_weights(actions.clamp(-1.0, 1.0))
    return th.einsum("bi,bj,bk,bijk->b", w[:, 0], w[:, 1], w[:, 2], occupied)


def move_end(observations: dict[str, th.Tensor], actions: th.Tensor, reach: float) -> th.Tensor:
    """(B, 3) in [-1, 1]: where a move ends relative to the UAV's voxel centre, in voxels: the action itself
    for waypoints from the voxel centre (``reach`` 0), otherwise the observed offset plus ``reach`` voxels
    per action unit (continuous velocity commands), clamped to the 27 voxels around the UAV."""
    if reach == 0.0:
        return actions
    return (observations["offset"].to(actions.dtype) + reach * actions).clamp(-1.0, 1.0)


FIELDS = ("occupancy_penalty",)
"""Its setting: ``hyperparameters.occupancy_penalty`` (DDPG; 0: off)."""


class OccupancyPenalty(TrainingTerm):
    """``scale`` times the occupied share of the actor's moves (``reach``: ``move_end``'s; 0 for waypoints)."""

    name = "occupancy_penalty"

    def __init__(self, scale: float, channel: int, reach: float):
        self.scale, self.channel, self.reach = float(scale), int(channel), float(reach)

    def actor_cost(self, model: Any, observations: dict[str, th.Tensor], actions: th.Tensor) -> th.Tensor:
        share = occupied_share(observations["map"], move_end(observations, actions, self.reach), self.channel)
        model.logger.record("train/occupied_share", float(share.detach().mean()))
        return self.scale * share.unsqueeze(1)


def check(preset: AgentPreset) -> None:
    scale = hyperparameter(preset, "occupancy_penalty")
    if scale == 0.0:
        return
    option = f"hyperparameters.occupancy_penalty={scale}"
    if preset.action_mode == CONTINUOUS:
        require_occupancy_channel(preset, option)
        if preset.env.get("observe_offset") is not True:
            raise ConfigError(
                f"{option} with action_mode 'continuous' needs env.observe_offset = true (where the UAV is in "
                f"its voxel decides which voxels a velocity command flies into)"
            )
    else:
        require_known_voxels(preset, option, discrete=False)


def term(preset: AgentPreset) -> OccupancyPenalty | None:
    scale = hyperparameter(preset, "occupancy_penalty")
    if scale <= 0.0:
        return None
    reach = preset.occupancy_reach if preset.action_mode == CONTINUOUS else 0.0
    return OccupancyPenalty(scale, preset.occupancy_channel, reach)
