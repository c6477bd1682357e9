"""Training options as declared terms: the one registry of the options an agent preset can turn on.

Each option is a module here (``base.py`` says what one holds): its settings' names (``FIELDS``), its
checks (``check``), its term for the algorithm's ``train()`` (``term``), and where it changes the replay,
its buffer (``replay``). ``AgentPreset`` runs every option's check; the factory builds the model's terms
and replay buffer from here. Adding an option is one new module and its name in ``OPTIONS``
(CONTRIBUTING.md, "Adding a training option").

``REMOVED`` lists the options that no committed policy or recipe used and that were taken out, with the
value that meant "off": an old ``policy.json``, run folder or recipe that holds one at that value reads as
before, any other value is refused by ``removed_option_error`` naming the option.
"""

from __future__ import annotations

import importlib
from types import ModuleType
from typing import TYPE_CHECKING, Any

from uav_mujoco.errors import ConfigError

if TYPE_CHECKING:
    from uav_mujoco.agents.preset import AgentPreset
    from uav_mujoco.agents.terms.base import TrainingTerm

OPTIONS = ("collision_replay", "prioritised_replay", "shield_target", "occupancy_penalty", "mask_margin")
"""Every training option, by its module's name here, in the order their terms enter a loss (DDPG's actor
costs: the shield target's, then the occupancy penalty's). The modules are imported when first asked for
(``options()``): they need torch, which importing the package or reading a preset's keys does not."""


def options() -> tuple[ModuleType, ...]:
    """The option modules of ``OPTIONS``, in its order."""
    return tuple(importlib.import_module(f"{__name__}.{name}") for name in OPTIONS)


REMOVED: dict[str, dict[str, Any]] = {
    "hyperparameters": {
        "mask_cost": 0.0,
        "n_step_returns": 1,
        "occupancy_sphere": 0.0,
        "occupancy_servo": 0,
        "shield_target_margin": 0.0,
    },
    "policy": {"share_extractor": False},
}
"""Per preset table, the removed options and their 'off' values (the last commit that had them: the
CHANGELOG's entry for their removal)."""


def check_options(preset: AgentPreset) -> None:
    """Every option's check, as ``AgentPreset`` runs them at construction."""
    for option in options():
        option.check(preset)


def option_fields() -> set[str]:
    """The hyperparameter names the options own (the algorithm's constructor does not take them)."""
    return {name for option in options() for name in option.FIELDS}


def terms_of(preset: AgentPreset) -> tuple[TrainingTerm, ...]:
    """The terms of the options ``preset`` turns on, in ``OPTIONS``' order."""
    return tuple(t for option in options() if hasattr(option, "term") and (t := option.term(preset)) is not None)


def replay_of(preset: AgentPreset, kwargs: dict[str, Any]) -> dict[str, Any]:
    """The replay-buffer arguments of ``preset`` (its checks let at most one option change the buffer)."""
    for option in options():
        if hasattr(option, "replay") and (settings := option.replay(preset, kwargs)) is not None:
            return settings
    return {"replay_buffer_kwargs": kwargs}


def drop_removed(table: str, raw: dict[str, Any], where: str) -> dict[str, Any]:
    """``raw`` (a preset's ``table``) without the removed options that hold their 'off' value; a removed
    option at any other value raises ``removed_option_error``."""
    removed = REMOVED.get(table, {})
    out = {}
    for key, value in raw.items():
        if key not in removed:
            out[key] = value
        elif value != removed[key] or isinstance(value, bool) != isinstance(removed[key], bool):
            raise removed_option_error(f"{table}.{key}", value, removed[key], where)
    return out


def removed_option_error(name: str, value: Any, off: Any, where: str) -> ConfigError:
    return ConfigError(
        f"{where} {name}={value!r} is refused: the option {name.split('.')[-1]} was removed (no committed policy or "
        f"recipe used it; see CHANGELOG.md); remove the key or set it to {off!r}, or train at a commit that has it"
    )
