"""The checks of the preset options that add a term to a loss or change the replay batch
(``collision_replay``, ``prioritised_replay``, ``occupancy_penalty`` and its shapes, ``shield_target`` and its
margin, ``mask_margin``, ``mask_cost``):
each needs the map channel, action mode and observations its term reads, and names what to change."""

from __future__ import annotations

from typing import TYPE_CHECKING

from uav_mujoco.env.actions import CONTINUOUS, WAYPOINT
from uav_mujoco.errors import ConfigError

if TYPE_CHECKING:
    from uav_mujoco.agents.preset import AgentPreset


def check_loss_terms(preset: AgentPreset) -> None:
    """Every check below, as ``AgentPreset`` runs them at construction."""
    check_collision_replay(preset)
    check_prioritised_replay(preset)
    check_occupancy_penalty(preset)
    check_shield_target(preset)
    check_mask_terms(preset)


def check_collision_replay(preset: AgentPreset) -> None:
    share = preset.collision_replay
    if isinstance(share, bool) or not isinstance(share, (int, float)) or not 0.0 <= share < 1.0:
        raise ConfigError(f"collision_replay={share!r} is invalid: must be a number in [0, 1) (0: off)")
    if share == 0.0:
        return
    steps = getattr(preset.hyperparameters, "n_step_returns", 1)
    if steps > 1:
        raise ConfigError(
            f"collision_replay={share} is invalid with hyperparameters.n_step_returns={steps}: "
            "the known-rule collisions are one-step transitions (set one of them to its default)"
        )
    if preset.algorithm == "ppo":
        raise ConfigError("collision_replay is invalid for ppo: it has no replay buffer (dqn, ddpg only)")
    require_known_voxels(preset, f"collision_replay={share}", discrete=True)
    if preset.vec_normalize:
        raise ConfigError(f"collision_replay={share} is invalid with vec_normalize = true (rewards are raw)")


def check_prioritised_replay(preset: AgentPreset) -> None:
    alpha = getattr(preset.hyperparameters, "prioritised_replay", 0.0)
    if alpha == 0.0:
        return
    option = f"hyperparameters.prioritised_replay={alpha}"
    clashes = {
        "collision_replay": (preset.collision_replay, 0.0),
        "hyperparameters.n_step_returns": (getattr(preset.hyperparameters, "n_step_returns", 1), 1),
        "n_envs": (preset.n_envs, 1),
    }
    for name, (value, allowed) in clashes.items():
        if value != allowed:
            raise ConfigError(
                f"{option} is invalid with {name}={value}: the prioritised buffer draws one env's one-step "
                f"transitions (set {name} = {allowed}, or prioritised_replay = 0)"
            )
    if preset.policy.share_extractor:
        raise ConfigError(
            f"{option} is invalid with policy.share_extractor = true (its update has no weighted critic "
            "loss); set one of them off"
        )


def check_occupancy_penalty(preset: AgentPreset) -> None:
    scale = getattr(preset.hyperparameters, "occupancy_penalty", 0.0)
    sphere = getattr(preset.hyperparameters, "occupancy_sphere", 0.0)
    if sphere > 0.0 and (scale == 0.0 or preset.action_mode != CONTINUOUS):
        raise ConfigError(
            f"hyperparameters.occupancy_sphere={sphere} shapes the occupancy penalty on continuous velocity "
            f"commands: it needs hyperparameters.occupancy_penalty > 0 (got {scale}) and action_mode "
            f"'continuous' (got {preset.action_mode!r}); set it to 0 otherwise"
        )
    servo = getattr(preset.hyperparameters, "occupancy_servo", 0)
    if servo and (scale == 0.0 or preset.action_mode != CONTINUOUS or preset.env.get("observe_velocity") is not True):
        raise ConfigError(
            f"hyperparameters.occupancy_servo={servo} needs hyperparameters.occupancy_penalty > 0 (got {scale}), "
            f"action_mode 'continuous' (got {preset.action_mode!r}) and env.observe_velocity = true (the servo "
            "starts from the observed velocity); set it to 0 otherwise"
        )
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
    if preset.policy.share_extractor:
        raise ConfigError(
            f"hyperparameters.occupancy_penalty={scale} is invalid with policy.share_extractor = true "
            "(that actor loss does not read the penalised critic); set one of them off"
        )


def check_shield_target(preset: AgentPreset) -> None:
    pull = getattr(preset.hyperparameters, "shield_target", 0.0)
    margin = getattr(preset.hyperparameters, "shield_target_margin", 0.0)
    if pull == 0.0:
        if margin > 0.0:
            raise ConfigError(
                f"hyperparameters.shield_target_margin={margin} is invalid with shield_target = 0: it is the "
                "margin of the target's shield (set shield_target > 0, or the margin to 0)"
            )
        return
    option = f"hyperparameters.shield_target={pull}"
    if margin > 0.0:  # 0: the flying shield's own margin, nothing to bound
        limits = preset.env_config("perm1").velocity_limits
        room = limits.voxel / 2 - limits.radius
        if margin >= room:
            raise ConfigError(
                f"hyperparameters.shield_target_margin={margin} is invalid: must be below {room:g} m (half a "
                "voxel minus the UAV's radius: a larger margin leaves no safe place in a voxel beside a wall)"
            )
    observed = all(preset.env.get(name) is True for name in ("observe_offset", "observe_velocity"))
    if preset.action_mode != CONTINUOUS or not observed:
        raise ConfigError(
            f"{option} pulls velocity commands toward the velocity shield's: it needs action_mode 'continuous' "
            f"(got {preset.action_mode!r}) and env.observe_offset = env.observe_velocity = true (the shield reads "
            "where the UAV is in its voxel and how fast it flies); set it to 0 otherwise"
        )
    require_occupancy_channel(preset, option)
    if preset.policy.share_extractor:
        raise ConfigError(
            f"{option} is invalid with policy.share_extractor = true (that actor loss does not read the "
            "shaped critic); set one of them off"
        )


def check_mask_terms(preset: AgentPreset) -> None:
    """DQN's mask margin and PPO's mask cost read the shield's mask of the 27 moves from the map."""
    for name in ("mask_margin", "mask_cost"):
        value = getattr(preset.hyperparameters, name, 0.0)
        if value > 0.0:
            require_known_voxels(preset, f"hyperparameters.{name}={value}", discrete=True)
    cost, ent_coef = getattr(preset.hyperparameters, "mask_cost", 0.0), getattr(preset.hyperparameters, "ent_coef", 0.0)
    if cost > 0.0 and ent_coef <= 0.0:
        raise ConfigError(
            f"hyperparameters.mask_cost={cost} rides on PPO's entropy bonus and needs ent_coef > 0 "
            f"(got ent_coef={ent_coef}); set ent_coef > 0 or mask_cost = 0"
        )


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
