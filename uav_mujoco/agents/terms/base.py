"""What a training option is: a term an algorithm's one ``train()`` calls, and the checks every option's
settings share.

An option is one module of ``agents/terms/`` that holds its settings' names (``FIELDS``: the
hyperparameter or preset keys it owns), its checks (``check(preset)``, run when an ``AgentPreset`` is
built), and what it adds to training: ``term(preset)``, a ``TrainingTerm`` for the update, or None where
the option is off; and, for an option that changes the replay, ``replay(preset)``, the replay-buffer
arguments. ``terms/__init__.py`` lists the options (``OPTIONS``), the one registry the preset and the
factory read.

A ``TrainingTerm`` implements the hooks of the algorithms it serves and leaves the others as they are:

- ``q_loss`` (DQN): a scalar added to the TD loss;
- ``actor_cost`` (DDPG): a (B, 1) cost subtracted from the critic's value in the actor loss;
- ``critic_weights`` (DDPG): (B, 1) weights of each transition's squared TD error in the critic loss;
- ``after_critic`` (DDPG): told each transition's absolute TD error after the critic's step.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, ClassVar

import torch as th

from uav_mujoco.env.actions import WAYPOINT
from uav_mujoco.errors import ConfigError

if TYPE_CHECKING:
    from uav_mujoco.agents.preset import AgentPreset


class TrainingTerm:
    """One option's contribution to an update; every hook does nothing until a term implements it."""

    name: ClassVar[str] = ""
    """The option's name, also the key its value is logged under (``train/<name>``)."""

    def q_loss(self, model: Any, q_values: th.Tensor, batch: Any) -> th.Tensor | None:
        """DQN: a scalar added to the TD loss, from the online Q-values (B, n_actions) of ``batch``."""
        return None

    def actor_cost(self, model: Any, observations: Any, actions: th.Tensor) -> th.Tensor | None:
        """DDPG: a (B, 1) cost subtracted from the critic's value of the actor's ``actions``."""
        return None

    def critic_weights(self, model: Any, batch: Any) -> th.Tensor | None:
        """DDPG: (B, 1) weights of the squared TD errors of ``batch`` in the critic loss (None: mean)."""
        return None

    def after_critic(self, model: Any, td_errors: th.Tensor) -> None:
        """DDPG: the absolute TD error (B,) of each transition of the batch the critic just fitted."""


def require_occupancy_channel(preset: AgentPreset, option: str) -> None:
    if "occupancy" not in preset.map_channels:
        raise ConfigError(f"{option} needs the 'occupancy' map channel; map_channels={list(preset.map_channels)}")


def require_known_voxels(preset: AgentPreset, option: str, discrete: bool) -> None:
    """An option that reads a move's target voxel from the map needs the occupancy channel and moves
    that end in known voxels (waypoints from the voxel centre, or discrete moves where ``discrete``)."""
    require_occupancy_channel(preset, option)
    mode, origin = preset.action_mode, preset.env.get("waypoint_origin", "position")
    if (discrete and mode == "discrete") or (mode == WAYPOINT and origin == "voxel"):
        return
    modes = "'discrete', or 'waypoint'" if discrete else "'waypoint'"
    raise ConfigError(
        f"{option} needs moves to known voxels: action_mode {modes} with env.waypoint_origin='voxel' "
        f"(got action_mode={mode!r}, waypoint_origin={origin!r})"
    )


def hyperparameter(preset: AgentPreset, name: str, default: float = 0.0) -> Any:
    """``preset.hyperparameters.<name>``, or ``default`` for an algorithm whose table has no such key."""
    return getattr(preset.hyperparameters, name, default)
