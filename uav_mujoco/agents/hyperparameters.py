"""The typed parts of an agent preset: each algorithm's hyperparameters (Table II, SB3's argument names)
and the network (the preset files' ``[policy]`` table), each checked at construction."""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any, ClassVar, Union

from uav_mujoco.errors import ConfigError

DEFAULT_CONV2_PADDING = 1
"""``[policy] conv2_padding`` where a preset or a saved model does not say: the extractor of the committed
policies (``extractor.VoxelExtractor``; 0 is the cheaper unpadded layer)."""


def _check_numbers(owner: Any, where: str) -> None:
    """Each field of a hyperparameter dataclass: an integer where annotated ``int`` (an integral float
    such as ``1e5`` is taken), otherwise a finite number; booleans and NaN are refused."""
    for f in fields(owner):
        value = getattr(owner, f.name)
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise ConfigError(f"{where}.{f.name}={value!r} is invalid: must be a finite number")
        if f.type == "int":
            if value != int(value):
                raise ConfigError(f"{where}.{f.name}={value!r} is invalid: must be an integer")
            object.__setattr__(owner, f.name, int(value))


@dataclass(frozen=True)
class PPOHyperparameters:
    """Table II's PPO settings (SB3 ``PPO`` arguments)."""

    learning_rate: float
    n_steps: int
    batch_size: int
    n_epochs: int
    gamma: float
    ent_coef: float

    def __post_init__(self) -> None:
        _check_numbers(self, "hyperparameters")
        _at_least(self, "hyperparameters", ("n_steps", "batch_size", "n_epochs"), 1)


@dataclass(frozen=True)
class DQNHyperparameters:
    """Table II's DQN settings (SB3 ``DQN`` arguments) and ``gradient_steps_continued`` (not in Table II:
    gradient steps per ``train_freq`` in a stage started from trained weights; 0: ``gradient_steps``)."""

    learning_rate: float
    batch_size: int
    buffer_size: int
    gamma: float
    tau: float
    target_update_interval: int
    train_freq: int
    gradient_steps: int
    exploration_initial_eps: float
    exploration_final_eps: float
    exploration_fraction: float
    learning_starts: int
    gradient_steps_continued: int = 0
    mask_margin: float = 0.0
    """Not in Table II: reward units by which the TD loss's added term holds the moves the shield masks
    below the best allowed move (``terms/mask_margin.py``); 0: off."""

    def __post_init__(self) -> None:
        _check_numbers(self, "hyperparameters")
        counts = ("batch_size", "buffer_size", "target_update_interval", "train_freq")
        _at_least(self, "hyperparameters", counts, 1)
        _check_continued(self)
        _non_negative(self, "hyperparameters", ("mask_margin",))


@dataclass(frozen=True)
class DDPGHyperparameters:
    """Table II's DDPG settings (``algorithms.NavDDPG`` arguments; the actor's and the critic's learning
    rates apart), with TD3's options off by default and two extensions not in the paper."""

    learning_rate: float
    critic_learning_rate: float
    batch_size: int
    buffer_size: int
    tau: float
    gamma: float
    train_freq: int
    gradient_steps: int
    weight_decay: float
    learning_starts: int
    gradient_steps_continued: int = 0
    policy_delay: int = 1
    """DDPG: the actor and targets follow every critic step (TD3: 2)."""
    target_policy_noise: float = 0.0
    target_noise_clip: float = 0.0
    occupancy_penalty: float = 0.0
    """Actor-loss cost of moves aimed at occupied voxels (``terms/occupancy_penalty.py``); 0: off."""
    shield_target: float = 0.0
    """Continuous commands: actor-loss cost per squared action unit of the gap between the actor's command
    and the command the velocity shield would fly in its place (``terms/shield_target.py``); 0: off."""
    prioritised_replay: float = 0.0
    """Not in Table II: the exponent alpha of proportional prioritised replay (``terms/prioritised_replay.py``),
    transitions drawn in proportion to |TD error| ** alpha; 0: uniform replay."""
    prioritised_replay_beta: float = 0.4
    """With ``prioritised_replay``: the exponent of the importance weights (1: the sampling bias undone)."""

    def __post_init__(self) -> None:
        _check_numbers(self, "hyperparameters")
        _in_unit_interval(self, "hyperparameters", ("prioritised_replay", "prioritised_replay_beta"))
        counts = ("batch_size", "buffer_size", "train_freq", "policy_delay")
        _at_least(self, "hyperparameters", counts, 1)
        _check_continued(self)
        names = ("target_policy_noise", "target_noise_clip", "occupancy_penalty", "weight_decay", "shield_target")
        _non_negative(self, "hyperparameters", names)


Hyperparameters = Union[PPOHyperparameters, DQNHyperparameters, DDPGHyperparameters]
HYPERPARAMETERS: dict[str, type] = {"ppo": PPOHyperparameters, "dqn": DQNHyperparameters, "ddpg": DDPGHyperparameters}


def _at_least(owner: Any, where: str, names: tuple[str, ...], low: int) -> None:
    for name in names:
        if getattr(owner, name) < low:
            raise ConfigError(f"{where}.{name}={getattr(owner, name)!r} is invalid: must be an integer >= {low}")


def _non_negative(owner: Any, where: str, names: tuple[str, ...]) -> None:
    for name in names:
        if getattr(owner, name) < 0:
            raise ConfigError(f"{where}.{name}={getattr(owner, name)!r} is invalid: must be a finite number >= 0")


def _in_unit_interval(owner: Any, where: str, names: tuple[str, ...]) -> None:
    for name in names:
        if not 0.0 <= getattr(owner, name) <= 1.0:
            raise ConfigError(f"{where}.{name}={getattr(owner, name)!r} is invalid: must be in [0, 1]")


def _check_continued(hyper: DQNHyperparameters | DDPGHyperparameters) -> None:
    if hyper.gradient_steps_continued < 0:
        raise ConfigError(
            f"hyperparameters.gradient_steps_continued={hyper.gradient_steps_continued!r} is invalid: must be an "
            "integer >= 0 (gradient steps per train_freq in stages started from trained weights; 0: gradient_steps)"
        )


@dataclass(frozen=True)
class PolicyNetwork:
    """The preset's ``[policy]`` table: the heads after ``VoxelExtractor`` and the extractor's options."""

    net_arch: tuple[int, ...] = (128, 128)
    conv2_padding: int = DEFAULT_CONV2_PADDING
    """0 drops the second conv layer's zero padding (5 -> 2 per side, a cheaper update)."""
    n_critics: int = 1
    """DDPG's single critic (2: TD3's clipped double-Q target)."""

    KEYS: ClassVar[dict[str, tuple[str, ...]]] = {
        "ppo": ("net_arch", "conv2_padding"),
        "dqn": ("net_arch", "conv2_padding"),
        "ddpg": ("net_arch", "conv2_padding", "n_critics"),
    }
    """The keys each algorithm's ``[policy]`` table takes."""

    def __post_init__(self) -> None:
        arch = self.net_arch
        if not isinstance(arch, (list, tuple)) or not all(
            isinstance(n, int) and not isinstance(n, bool) and n >= 1 for n in arch
        ):
            raise ConfigError(f"policy.net_arch={arch!r} is invalid: must be a list of layer widths >= 1")
        object.__setattr__(self, "net_arch", tuple(arch))
        if isinstance(self.conv2_padding, bool) or self.conv2_padding not in (0, 1):
            raise ConfigError(
                f"policy.conv2_padding={self.conv2_padding!r} is invalid: must be 0 or 1 (1: the default extractor)"
            )
        if isinstance(self.n_critics, bool) or not isinstance(self.n_critics, int) or not 1 <= self.n_critics <= 4:
            raise ConfigError(f"policy.n_critics={self.n_critics!r} is invalid: must be an integer from 1 to 4")
