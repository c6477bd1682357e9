"""Hyperparameter presets (data files, one per algorithm) and their overrides from a CLI or a TOML file."""

from __future__ import annotations

import copy
import tomllib
from importlib import resources
from typing import Any

from uav_mujoco.errors import ConfigError

ALGORITHMS = ("ppo", "dqn", "ddpg")
ACTION_MODES = {"ppo": ("discrete", "continuous", "waypoint"), "dqn": ("discrete",), "ddpg": ("continuous", "waypoint")}


ENV_TABLE = "env"
"""Preset table of EnvConfig fields applied to the algorithm's env (training, evaluation, recording)."""
REWARD_TABLE = "reward_scales"
"""Preset table of RewardConfig fields (goal, collision, dist, time, step) that replace the named Table I
reward preset's scales; empty: Table I exactly."""
ENV_FIXED = ("scene", "map", "reward", "action_mode")
"""EnvConfig fields a preset sets through its own keys (permutation, map_channels, reward, action_mode)."""

DEFAULT_CONV2_PADDING = 1
"""``[policy] conv2_padding`` where a preset or a saved model does not say: the extractor of the committed
policies (``extractor.VoxelExtractor``; 0 is the cheaper unpadded layer)."""

VARIANTS = ("paper", "tuned")
"""``paper``: Table II exactly (``presets/<algo>.toml``). ``tuned``: the settings that learn within a
two-core CPU budget (``presets/<algo>_tuned.toml``: the paper preset with the changes it lists)."""


def load_preset(algorithm: str, variant: str = "paper") -> dict[str, Any]:
    """The ``variant`` preset of ``algorithm`` as a nested dict (``paper``: Table II)."""
    if algorithm not in ALGORITHMS:
        raise ConfigError(f"algorithm={algorithm!r} is invalid: must be one of {', '.join(ALGORITHMS)}")
    if variant not in VARIANTS:
        raise ConfigError(f"preset={variant!r} is invalid: must be one of {', '.join(VARIANTS)}")
    folder = resources.files(__package__).joinpath("presets")
    preset = tomllib.loads(folder.joinpath(f"{algorithm}.toml").read_text())
    if variant != "paper":
        changes = tomllib.loads(folder.joinpath(f"{algorithm}_{variant}.toml").read_text())
        preset = _merge(preset, changes, f"{algorithm}_{variant}.toml")
    preset["variant"] = variant
    return preset


def merge(preset: dict[str, Any], changes: dict[str, Any], where: str = "override") -> dict[str, Any]:
    """A copy of ``preset`` with ``changes`` (nested dict) applied; unknown keys raise, listing valid ones."""
    out = _merge(preset, changes, where)
    validate(out)
    return out


def _merge(preset: dict[str, Any], changes: dict[str, Any], where: str) -> dict[str, Any]:
    out = copy.deepcopy(preset)
    for key, value in changes.items():
        if key not in out and key != "variant":
            raise ConfigError(f"{where} key {key!r} is invalid: valid keys are {', '.join(sorted(out))}")
        if key in (ENV_TABLE, REWARD_TABLE):  # free-form EnvConfig / RewardConfig fields, checked by validate()
            if not isinstance(value, dict):
                kind = "EnvConfig" if key == ENV_TABLE else "RewardConfig"
                raise ConfigError(f"{where} key {key!r} must be a table of {kind} fields")
            out[key] = {**out[key], **value}
        elif isinstance(out[key], dict):
            if not isinstance(value, dict):
                raise ConfigError(f"{where} key {key!r} must be a table of {', '.join(sorted(out[key]))}")
            out[key] = _merge(out[key], value, f"{where} {key}")
        else:
            out[key] = value
    return out


def parse_assignment(text: str) -> dict[str, Any]:
    """'hyperparameters.learning_rate=3e-4' -> {'hyperparameters': {'learning_rate': 0.0003}} (TOML values)."""
    if "=" not in text:
        raise ConfigError(f"--set {text!r} is invalid: use KEY=VALUE, e.g. hyperparameters.learning_rate=3e-4")
    key, raw = (part.strip() for part in text.split("=", 1))
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw  # a bare word, e.g. a preset name
    out: dict[str, Any] = {}
    node = out
    parts = key.split(".")
    for part in parts[:-1]:
        node = node.setdefault(part, {})
    node[parts[-1]] = value
    return out


def split_assignments(texts: list[str]) -> tuple[dict[str, Any], dict[str, dict[str, Any]]]:
    """``--set`` assignments as (changes for every algorithm, changes per algorithm): a key starting with
    an algorithm's name ('ddpg.action_mode=waypoint') goes to that algorithm only."""
    changes_all: dict[str, Any] = {}
    by_algorithm: dict[str, dict[str, Any]] = {a: {} for a in ALGORITHMS}
    for text in texts:
        change = parse_assignment(text)
        key = next(iter(change))
        if key in ALGORITHMS:
            deep_update(by_algorithm[key], change[key])
        else:
            deep_update(changes_all, change)
    return changes_all, by_algorithm


def deep_update(target: dict[str, Any], change: dict[str, Any]) -> None:
    """Apply the nested ``change`` to ``target`` in place, table by table."""
    for key, value in change.items():
        if isinstance(value, dict) and isinstance(target.get(key), dict):
            deep_update(target[key], value)
        else:
            target[key] = value


def validate(preset: dict[str, Any]) -> None:
    algorithm = preset.get("algorithm")
    if algorithm not in ALGORITHMS:
        raise ConfigError(f"algorithm={algorithm!r} is invalid: must be one of {', '.join(ALGORITHMS)}")
    mode = preset.get("action_mode")
    if mode not in ACTION_MODES[algorithm]:
        raise ConfigError(
            f"action_mode={mode!r} does not fit {algorithm}: it takes "
            f"{' or '.join(repr(m) for m in ACTION_MODES[algorithm])}"
        )
    from uav_mujoco.env.rewards import REWARD_PRESETS

    if preset.get("reward") not in REWARD_PRESETS:
        raise ConfigError(f"reward={preset.get('reward')!r} is invalid: must be one of {', '.join(REWARD_PRESETS)}")
    preset_reward(preset)  # the reward's own checks: known fields, finite scales
    from uav_mujoco.env.sensor import MAP_CHANNELS, MapConfig

    channels = preset.get("map_channels", ["occupancy"])
    if not isinstance(channels, (list, tuple)):
        raise ConfigError(
            f"map_channels={channels!r} is invalid: must be a list of channels from {', '.join(MAP_CHANNELS)}"
        )
    MapConfig(channels=tuple(channels))  # the map's own check: known, distinct, non-empty
    env = preset.get(ENV_TABLE, {})
    from uav_mujoco.env.config import EnvConfig

    fixed = sorted(set(env) & set(ENV_FIXED))
    if fixed:
        raise ConfigError(
            f"env.{fixed[0]} is invalid in a preset: it is set by the preset's own keys "
            f"(permutation, map_channels, reward, action_mode)"
        )
    unknown = sorted(set(env) - set(EnvConfig.__dataclass_fields__))
    if unknown:
        raise ConfigError(
            f"env.{unknown[0]} is invalid: valid EnvConfig fields are "
            f"{', '.join(sorted(set(EnvConfig.__dataclass_fields__) - set(ENV_FIXED)))}"
        )
    EnvConfig(action_mode=mode, **env)  # the config's own checks name the field and the allowed values
    n_envs = preset.get("n_envs")
    if isinstance(n_envs, bool) or not isinstance(n_envs, int) or n_envs < 1:
        raise ConfigError(f"n_envs={n_envs!r} is invalid: must be an integer >= 1")
    critics = preset.get("policy", {}).get("n_critics", 1)
    if isinstance(critics, bool) or not isinstance(critics, int) or not 1 <= critics <= 4:
        raise ConfigError(f"policy.n_critics={critics!r} is invalid: must be an integer from 1 to 4")
    share = preset.get("policy", {}).get("share_extractor", False)
    if not isinstance(share, bool):
        raise ConfigError(f"policy.share_extractor={share!r} is invalid: must be true or false")
    padding = preset.get("policy", {}).get("conv2_padding", DEFAULT_CONV2_PADDING)
    if isinstance(padding, bool) or padding not in (0, 1):
        raise ConfigError(f"policy.conv2_padding={padding!r} is invalid: must be 0 or 1 (1: the default extractor)")
    _validate_collision_replay(preset, tuple(channels))
    hyper = preset["hyperparameters"]
    for key, value in hyper.items():
        if isinstance(value, bool) or not isinstance(value, (int, float)) or value != value:
            raise ConfigError(f"hyperparameters.{key}={value!r} is invalid: must be a number")
    later = hyper.get("gradient_steps_continued", 0)
    if later != int(later) or later < 0:
        raise ConfigError(
            f"hyperparameters.gradient_steps_continued={later!r} is invalid: must be an integer >= 0 "
            "(gradient steps per train_freq in stages started from trained weights; 0: gradient_steps)"
        )
    # DDPG's TD3 options (factory.DDPGTwoRates)
    delay = hyper.get("policy_delay", 1)
    if delay != int(delay) or delay < 1:
        raise ConfigError(f"hyperparameters.policy_delay={delay!r} is invalid: must be an integer >= 1")
    for key in ("target_policy_noise", "target_noise_clip", "occupancy_penalty"):
        if not 0 <= hyper.get(key, 0.0) < float("inf"):
            raise ConfigError(f"hyperparameters.{key}={hyper[key]!r} is invalid: must be a finite number >= 0")
    _validate_occupancy_penalty(preset, tuple(channels))


def _validate_occupancy_penalty(preset: dict[str, Any], channels: tuple[str, ...]) -> None:
    """``hyperparameters.occupancy_penalty`` (DDPG; ``occupancy_penalty.py``): reads the move's target
    voxels from the map, so it needs the occupancy channel and waypoints counted from the voxel centre."""
    scale = preset["hyperparameters"].get("occupancy_penalty", 0.0)
    if scale == 0.0:
        return
    _require_known_voxels(f"hyperparameters.occupancy_penalty={scale}", preset, channels, discrete=False)
    if preset.get("policy", {}).get("share_extractor", False):
        raise ConfigError(
            f"hyperparameters.occupancy_penalty={scale} is invalid with policy.share_extractor = true "
            "(that actor loss does not read the penalised critic); set one of them off"
        )


def _validate_collision_replay(preset: dict[str, Any], channels: tuple[str, ...]) -> None:
    """``collision_replay`` (DQN, DDPG): a share in [0, 1) of each replay batch made of known-rule collisions
    (``collision_replay.py``); exact only where a move's target is a voxel the map describes."""
    share = preset.get("collision_replay", 0.0)
    if isinstance(share, bool) or not isinstance(share, (int, float)) or not 0.0 <= share < 1.0:
        raise ConfigError(f"collision_replay={share!r} is invalid: must be a number in [0, 1) (0: off)")
    if share == 0.0:
        return
    if preset["algorithm"] == "ppo":
        raise ConfigError("collision_replay is invalid for ppo: it has no replay buffer (dqn, ddpg only)")
    _require_known_voxels(f"collision_replay={share}", preset, channels, discrete=True)
    if preset.get("vec_normalize"):
        raise ConfigError(f"collision_replay={share} is invalid with vec_normalize = true (rewards are raw)")


def _require_known_voxels(option: str, preset: dict[str, Any], channels: tuple[str, ...], discrete: bool) -> None:
    """An option that reads a move's target voxel from the map: it needs the occupancy channel, and moves
    that end in known voxels (waypoints from the voxel centre, or discrete moves where ``discrete``)."""
    if "occupancy" not in channels:
        raise ConfigError(f"{option} needs the 'occupancy' map channel; map_channels={list(channels)}")
    mode, origin = preset["action_mode"], preset.get(ENV_TABLE, {}).get("waypoint_origin", "position")
    if (discrete and mode == "discrete") or (mode == "waypoint" and origin == "voxel"):
        return
    modes = "'discrete', or 'waypoint'" if discrete else "'waypoint'"
    raise ConfigError(
        f"{option} needs moves to known voxels: action_mode {modes} with env.waypoint_origin='voxel' "
        f"(got action_mode={mode!r}, waypoint_origin={origin!r})"
    )


def preset_reward(preset: dict[str, Any]):
    """The RewardConfig a preset trains with: its Table I preset ``reward`` with ``reward_scales`` applied."""
    from dataclasses import fields, replace

    from uav_mujoco.env.rewards import RewardConfig

    scales = preset.get(REWARD_TABLE, {})
    valid = [f.name for f in fields(RewardConfig)]
    unknown = sorted(set(scales) - set(valid))
    if unknown:
        raise ConfigError(f"{REWARD_TABLE}.{unknown[0]} is invalid: valid reward scales are {', '.join(valid)}")
    return replace(RewardConfig.preset(preset["reward"]), **scales)
