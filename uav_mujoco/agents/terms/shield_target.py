"""A known-rule term in DDPG's actor loss for velocity commands: how far the actor's command is from the
one the velocity shield would fly in its place.

Not in the paper. Flown with the shield (``env.shield.safe_velocity``: the command nearest to the actor's
whose predicted flight keeps the UAV's sphere clear of the voxels its map shows occupied) the committed
velocity DDPG reaches 0.96-0.99 of the validation and test goals in perm 6, against 0.71-0.79 without: its
commands are right except beside walls, where it grazes them. The occupancy penalty's shapes
(``occupancy_penalty.py``) cost commands by where they end or what a sphere touches, and left the grazing
where it was; this term gives the actor the shield's own answer as a target instead: for the batch's
observations and the actor's commands u, ``shield_gap`` is |u - shield(u)|^2 with the shield's command
held fixed (no gradient through it). It is 0 wherever u is already safe, so the term only pulls the
commands the shield would bend, toward the bent ones. ``ShieldTarget`` subtracts ``shield_target`` times
it from the critic's value in DDPG's actor loss; the critic still learns the returns of the unshielded flight.

The shield runs in numpy per observation (about 1 ms), so the term is read on at most ``SAMPLES`` of the
batch's observations with an occupied voxel within the shield's reach and scaled to estimate the batch
mean (an observation with none has gap 0).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
import torch as th

from uav_mujoco.agents.terms.base import TrainingTerm, hyperparameter, require_occupancy_channel
from uav_mujoco.env.actions import CONTINUOUS
from uav_mujoco.env.shield import NEAR, VelocityLimits, safe_velocity
from uav_mujoco.errors import ConfigError

if TYPE_CHECKING:
    from uav_mujoco.agents.preset import AgentPreset

FIELDS = ("shield_target",)
"""Its setting: ``hyperparameters.shield_target`` (DDPG, velocity commands; 0: off)."""

SAMPLES = 32
"""Observations of a batch the shield is run on, at most."""


def near_walls(maps: th.Tensor, channel: int) -> th.Tensor:
    """(B,) bool: whether channel ``channel`` of ``maps`` (B, C, n, n, n) holds an occupied voxel within
    ``NEAR`` voxels of the UAV's, the block the shield checks."""
    c = maps.shape[-1] // 2
    block = maps[:, channel, c - NEAR : c + NEAR + 1, c - NEAR : c + NEAR + 1, c - NEAR : c + NEAR + 1]
    return (block > 0.5).flatten(1).any(dim=1)


def shield_gap(
    observations: dict[str, th.Tensor], actions: th.Tensor, channel: int, limits: VelocityLimits, samples: int = SAMPLES
) -> th.Tensor:
    """(B,) >= 0: |u - shield(u)|^2 for up to ``samples`` of the observations near walls (the first ones
    of the batch, which is drawn at random), times the number near walls over the number read, so that the
    batch mean estimates the mean gap; 0 for the others. Needs ``obs["offset"]`` and ``obs["velocity"]``."""
    gap = th.zeros(len(actions), dtype=actions.dtype, device=actions.device)
    near = th.nonzero(near_walls(observations["map"], channel)).flatten()
    if len(near) == 0:
        return gap
    chosen = near[:samples]
    maps = (observations["map"][chosen, channel] > 0.5).cpu().numpy()
    offsets = observations["offset"][chosen].detach().cpu().numpy().astype(np.float64) * limits.voxel
    velocities = observations["velocity"][chosen].detach().cpu().numpy().astype(np.float64)
    commands = actions[chosen].detach().cpu().numpy().astype(np.float64)
    safe = np.stack([safe_velocity(u, o, v, m, limits) for u, o, v, m in zip(commands, offsets, velocities, maps)])
    target = th.as_tensor(safe, dtype=actions.dtype, device=actions.device)
    weight = len(near) / len(chosen)
    gap[chosen] = weight * ((actions[chosen] - target) ** 2).sum(dim=1)
    return gap


class ShieldTarget(TrainingTerm):
    """``pull`` times the shield gap of the actor's commands (the shield of ``limits`` on channel ``channel``)."""

    name = "shield_target"

    def __init__(self, pull: float, channel: int, limits: VelocityLimits):
        self.pull, self.channel, self.limits = float(pull), int(channel), limits

    def actor_cost(self, model: Any, observations: dict[str, th.Tensor], actions: th.Tensor) -> th.Tensor:
        gap = shield_gap(observations, actions, self.channel, self.limits)
        model.logger.record("train/shield_gap", float(gap.detach().mean()))
        return self.pull * gap.unsqueeze(1)


def check(preset: AgentPreset) -> None:
    pull = hyperparameter(preset, "shield_target")
    if pull == 0.0:
        return
    option = f"hyperparameters.shield_target={pull}"
    observed = all(preset.env.get(name) is True for name in ("observe_offset", "observe_velocity"))
    if preset.action_mode != CONTINUOUS or not observed:
        raise ConfigError(
            f"{option} pulls velocity commands toward the velocity shield's: it needs action_mode 'continuous' "
            f"(got {preset.action_mode!r}) and env.observe_offset = env.observe_velocity = true (the shield reads "
            "where the UAV is in its voxel and how fast it flies); set it to 0 otherwise"
        )
    require_occupancy_channel(preset, option)


def term(preset: AgentPreset) -> ShieldTarget | None:
    pull = hyperparameter(preset, "shield_target")
    if pull <= 0.0:
        return None
    return ShieldTarget(pull, preset.occupancy_channel, preset.env_config("perm1").velocity_limits)
