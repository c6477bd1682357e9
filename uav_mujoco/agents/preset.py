"""The agent preset: every setting of one agent, typed and checked at construction (``AgentPreset``).

An agent preset is the agent-side twin of ``EnvConfig``: the algorithm, its typed hyperparameters
(``PPOHyperparameters``, ``DQNHyperparameters``, ``DDPGHyperparameters``), the network
(``PolicyNetwork``), and the env it trains on (Table I reward, action mode, map channels, reward scales,
other EnvConfig fields). ``AgentPreset.load(algorithm, "paper" | "tuned")`` reads a *preset file*
(``presets/<algo>.toml``: Table II; ``presets/<algo>_tuned.toml``: the changes it lists);
``with_changes`` applies overrides (a recipe's tables, ``--set``) in the files' own layout;
``to_dict``/``from_dict`` are the serialised form that run folders (``config.json``) and policy folders
(``policy.json``) hold; ``env_config(permutation)`` / ``make_env(permutation)`` are the one route from an
agent to its env.

Vocabulary: the *algorithm* (``ppo``, ``dqn``, ``ddpg``), its *Table I reward* (named by the algorithm,
``RewardConfig.table_i``), the *preset file* (``paper`` or ``tuned``) and the *recipe* (a training
script of phases, ``uav_mujoco.training.recipe``) are four different things.
"""

from __future__ import annotations

import copy
import math
import tomllib
from dataclasses import dataclass, field, fields, replace
from importlib import resources
from typing import Any

import gymnasium as gym

from uav_mujoco.agents.hyperparameters import (
    DEFAULT_CONV2_PADDING,
    HYPERPARAMETERS,
    DDPGHyperparameters,
    DQNHyperparameters,
    Hyperparameters,
    PolicyNetwork,
    PPOHyperparameters,
)
from uav_mujoco.agents.terms import check_options, drop_removed
from uav_mujoco.env.actions import ALGORITHMS, check_action_mode, check_algorithm, paper_action_mode
from uav_mujoco.env.config import EnvConfig, permutation_config
from uav_mujoco.env.rewards import TABLE_I_REWARDS, RewardConfig
from uav_mujoco.env.sensor import MAP_CHANNELS, MapConfig
from uav_mujoco.errors import ConfigError

PRESET_FILES = ("paper", "tuned")
"""``paper``: Table II exactly (``presets/<algo>.toml``). ``tuned``: the settings that learn within a
two-core CPU budget (``presets/<algo>_tuned.toml``: the paper file with the changes it lists)."""

ENV_FIXED = ("scene", "map", "reward", "action_mode")
"""EnvConfig fields a preset sets through its own keys (permutation, map_channels, reward, action_mode)."""

TOP_KEYS = {
    "ppo": ("algorithm", "reward", "action_mode", "n_envs", "vec_normalize", "map_channels"),
    "dqn": ("algorithm", "reward", "action_mode", "n_envs", "vec_normalize", "map_channels", "collision_replay"),
    "ddpg": (
        "algorithm", "reward", "action_mode", "n_envs", "vec_normalize", "map_channels", "collision_replay", "ou_sigma",
    ),
}  # fmt: skip
"""The plain keys of each algorithm's preset files, in their order; the tables follow."""
TABLES = ("hyperparameters", "policy", "reward_scales", "env")
PRESET_FILE_KEY = "preset_file"


@dataclass(frozen=True)
class AgentPreset:
    """Every setting of one agent; ``from_dict`` / ``load`` build it, ``__post_init__`` checks it whole."""

    algorithm: str
    reward: str
    """The Table I reward the scales start from (``RewardConfig.table_i``)."""
    action_mode: str
    hyperparameters: Hyperparameters
    n_envs: int = 1
    vec_normalize: bool = False
    """Normalise the reward with SB3's ``VecNormalize`` (PPO)."""
    map_channels: tuple[str, ...] = ("occupancy",)
    collision_replay: float = 0.0
    """DQN, DDPG: share in [0, 1) of each replay batch made of known-rule collisions (``collision_replay.py``)."""
    ou_sigma: float = 0.2
    """DDPG: the Ornstein-Uhlenbeck exploration noise."""
    policy: PolicyNetwork = field(default_factory=PolicyNetwork)
    reward_scales: dict[str, float] = field(default_factory=dict)
    """RewardConfig scales replacing the Table I reward's; empty: Table I exactly."""
    env: dict[str, Any] = field(default_factory=dict)
    """Other EnvConfig fields of the agent's env (``observe_velocity``, ``command_speed`` ...)."""
    preset_file: str = "paper"
    """The preset file it started from (``paper`` or ``tuned``)."""

    def __post_init__(self) -> None:
        check_algorithm(self.algorithm)
        check_action_mode(self.algorithm, self.action_mode)
        if self.reward not in TABLE_I_REWARDS:
            raise ConfigError(f"reward={self.reward!r} is invalid: must be one of {', '.join(TABLE_I_REWARDS)}")
        if self.preset_file not in PRESET_FILES:
            raise ConfigError(f"preset={self.preset_file!r} is invalid: must be one of {', '.join(PRESET_FILES)}")
        if not isinstance(self.hyperparameters, HYPERPARAMETERS[self.algorithm]):
            raise ConfigError(f"hyperparameters of {self.algorithm} must be {HYPERPARAMETERS[self.algorithm].__name__}")
        if isinstance(self.n_envs, bool) or not isinstance(self.n_envs, int) or self.n_envs < 1:
            raise ConfigError(f"n_envs={self.n_envs!r} is invalid: must be an integer >= 1")
        if not isinstance(self.vec_normalize, bool):
            raise ConfigError(f"vec_normalize={self.vec_normalize!r} is invalid: must be true or false")
        channels = self.map_channels
        if not isinstance(channels, (list, tuple)):
            raise ConfigError(
                f"map_channels={channels!r} is invalid: must be a list of channels from {', '.join(MAP_CHANNELS)}"
            )
        object.__setattr__(self, "map_channels", tuple(channels))
        MapConfig(channels=self.map_channels)  # the map's own check: known, distinct, non-empty
        if not 0 < self.ou_sigma < math.inf:
            raise ConfigError(f"ou_sigma={self.ou_sigma!r} is invalid: must be a finite number > 0")
        self.reward_config()  # the reward's own checks: known scales, finite values
        self._check_env()
        check_options(self)

    # -- construction ---------------------------------------------------------------------------------
    @classmethod
    def load(cls, algorithm: str, preset_file: str = "paper") -> "AgentPreset":
        """The ``preset_file`` preset of ``algorithm`` (``paper``: Table II)."""
        check_algorithm(algorithm)
        if preset_file not in PRESET_FILES:
            raise ConfigError(f"preset={preset_file!r} is invalid: must be one of {', '.join(PRESET_FILES)}")
        folder = resources.files(__package__).joinpath("presets")
        raw = tomllib.loads(folder.joinpath(f"{algorithm}.toml").read_text())
        if preset_file != "paper":
            changes = tomllib.loads(folder.joinpath(f"{algorithm}_{preset_file}.toml").read_text())
            raw = merge_tables(raw, changes, f"{algorithm}_{preset_file}.toml")
        return cls.from_dict({**raw, PRESET_FILE_KEY: preset_file}, f"presets/{algorithm}.toml")

    @classmethod
    def from_dict(cls, raw: dict[str, Any], where: str = "preset") -> "AgentPreset":
        """A preset from its serialised form (a preset file's layout; ``variant`` is the older name of
        ``preset_file``); unknown keys raise, listing the valid ones."""
        raw = dict(raw)
        if "variant" in raw:
            raw.setdefault(PRESET_FILE_KEY, raw.pop("variant"))
        algorithm = check_algorithm(str(raw.get("algorithm")), f"{where} algorithm")
        valid = (*TOP_KEYS[algorithm], *TABLES, PRESET_FILE_KEY)
        unknown = sorted(set(raw) - set(valid))
        if unknown:
            raise ConfigError(
                f"{where} key {unknown[0]!r} is invalid for {algorithm}: valid keys are {', '.join(sorted(valid))}"
            )
        for table in TABLES:
            if not isinstance(raw.get(table, {}), dict):
                raise ConfigError(f"{where} key {table!r} must be a table")
        hyper_class = HYPERPARAMETERS[algorithm]
        hyper_raw = drop_removed("hyperparameters", raw.get("hyperparameters", {}), where)
        hyper = _typed(hyper_class, hyper_raw, f"{where} hyperparameters")
        policy_raw = drop_removed("policy", raw.get("policy", {}), where)
        allowed = PolicyNetwork.KEYS[algorithm]
        bad = sorted(set(policy_raw) - set(allowed))
        if bad:
            raise ConfigError(
                f"{where} key policy.{bad[0]} is invalid for {algorithm}: valid keys are {', '.join(allowed)}"
            )
        top = {k: raw[k] for k in TOP_KEYS[algorithm] if k in raw and k != "algorithm"}
        top.setdefault("reward", algorithm)
        top.setdefault("action_mode", paper_action_mode(algorithm))
        return cls(
            algorithm=algorithm,
            hyperparameters=hyper,
            policy=PolicyNetwork(**policy_raw),
            reward_scales=dict(raw.get("reward_scales", {})),
            env=dict(raw.get("env", {})),
            preset_file=raw.get(PRESET_FILE_KEY, "paper"),
            **top,
        )

    def to_dict(self) -> dict[str, Any]:
        """The serialised form, in the preset files' layout (what ``from_dict`` reads back)."""
        out: dict[str, Any] = {k: getattr(self, k) for k in TOP_KEYS[self.algorithm]}
        out["map_channels"] = list(self.map_channels)
        out["hyperparameters"] = {f.name: getattr(self.hyperparameters, f.name) for f in fields(self.hyperparameters)}
        out["policy"] = {k: getattr(self.policy, k) for k in PolicyNetwork.KEYS[self.algorithm]}
        out["policy"]["net_arch"] = list(self.policy.net_arch)
        out["reward_scales"] = dict(self.reward_scales)
        out["env"] = dict(self.env)
        out[PRESET_FILE_KEY] = self.preset_file
        return copy.deepcopy(out)

    def with_changes(self, changes: dict[str, Any], where: str = "override") -> "AgentPreset":
        """A copy with ``changes`` (nested tables, the preset files' layout) applied; unknown keys raise."""
        if not changes:
            return self
        changes = {k: drop_removed(k, v, where) if isinstance(v, dict) else v for k, v in changes.items()}
        return AgentPreset.from_dict(merge_tables(self.to_dict(), changes, where), where)

    # -- the env ----------------------------------------------------------------------------------------
    def reward_config(self) -> RewardConfig:
        """The Table I reward with ``reward_scales`` applied."""
        valid = [f.name for f in fields(RewardConfig)]
        unknown = sorted(set(self.reward_scales) - set(valid))
        if unknown:
            raise ConfigError(f"reward_scales.{unknown[0]} is invalid: valid reward scales are {', '.join(valid)}")
        return replace(RewardConfig.table_i(self.reward), **self.reward_scales)

    def env_config(self, permutation: str, **changes: Any) -> EnvConfig:
        """The EnvConfig this agent flies in ``permutation``; ``changes`` set other EnvConfig fields
        (``max_episode_steps`` ...), never the ones the agent was trained with (``ENV_FIXED``)."""
        fixed = sorted(set(changes) & set(ENV_FIXED))
        if fixed:
            raise ConfigError(
                f"{fixed[0]}=... is invalid here: an agent flies the {fixed[0]} it was trained with "
                f"(its preset); change other EnvConfig fields only"
            )
        return permutation_config(
            permutation,
            reward=self.reward_config(),
            action_mode=self.action_mode,
            map=MapConfig(channels=self.map_channels),
            **{**self.env, **changes},
        )

    def make_env(self, permutation: str, **changes: Any) -> gym.Env:
        """The agent's env of ``permutation`` (a mixture ``perm2+perm6`` too) under its ``TimeLimit``."""
        from uav_mujoco.env.nav_env import env_of_configs

        return env_of_configs(permutation, lambda name: self.env_config(name, **changes))

    @property
    def occupancy_channel(self) -> int:
        """Index of the 'occupancy' channel in the map (where an option that reads it is on)."""
        return self.map_channels.index("occupancy")

    # -- checks of options that span several settings ---------------------------------------------------
    def _check_env(self) -> None:
        fixed = sorted(set(self.env) & set(ENV_FIXED))
        if fixed:
            raise ConfigError(
                f"env.{fixed[0]} is invalid in a preset: it is set by the preset's own keys "
                f"(permutation, map_channels, reward, action_mode)"
            )
        unknown = sorted(set(self.env) - set(EnvConfig.__dataclass_fields__))
        if unknown:
            raise ConfigError(
                f"env.{unknown[0]} is invalid: valid EnvConfig fields are "
                f"{', '.join(sorted(set(EnvConfig.__dataclass_fields__) - set(ENV_FIXED)))}"
            )
        EnvConfig(action_mode=self.action_mode, **self.env)  # the config's own checks name the field

    @property
    def occupancy_reach(self) -> float:
        """Continuous mode: voxels per axis that an action component of 1 moves the UAV in one step."""
        config = self.env_config("perm1")
        return config.action_reach / config.scene.voxel_size


def _typed(cls: type, raw: dict[str, Any], where: str) -> Any:
    """``cls(**raw)`` with a ConfigError naming the unknown or missing keys."""
    names = [f.name for f in fields(cls)]
    unknown = sorted(set(raw) - set(names))
    if unknown:
        raise ConfigError(f"{where} key {unknown[0]!r} is invalid: valid keys are {', '.join(sorted(names))}")
    try:
        return cls(**raw)
    except TypeError as error:  # a required field missing
        raise ConfigError(f"{where} is incomplete ({error}): valid keys are {', '.join(sorted(names))}") from None


def merge_tables(base: dict[str, Any], changes: dict[str, Any], where: str) -> dict[str, Any]:
    """A copy of the serialised ``base`` with the nested ``changes`` applied; a key ``base`` lacks raises,
    listing the valid ones (``reward_scales`` and ``env`` take new keys: ``from_dict`` checks them)."""
    out = copy.deepcopy(base)
    for key, value in changes.items():
        if key not in out and key not in ("variant", PRESET_FILE_KEY):
            raise ConfigError(f"{where} key {key!r} is invalid: valid keys are {', '.join(sorted(out))}")
        if key in ("reward_scales", "env"):
            if not isinstance(value, dict):
                kind = "EnvConfig" if key == "env" else "RewardConfig"
                raise ConfigError(f"{where} key {key!r} must be a table of {kind} fields")
            out[key] = {**out[key], **value}
        elif isinstance(out.get(key), dict):
            if not isinstance(value, dict):
                raise ConfigError(f"{where} key {key!r} must be a table of {', '.join(sorted(out[key]))}")
            out[key] = merge_tables(out[key], value, f"{where} {key}")
        else:
            out[key] = value
    return out


__all__ = [
    "ALGORITHMS",
    "DEFAULT_CONV2_PADDING",
    "AgentPreset",
    "DDPGHyperparameters",
    "DQNHyperparameters",
    "PPOHyperparameters",
    "PRESET_FILES",
    "PolicyNetwork",
    "merge_tables",
]
