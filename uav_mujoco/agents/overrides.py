"""Preset overrides as users write them: ``--set KEY=VALUE`` assignments and per-algorithm tables
(``[dqn]`` in a ``--config`` file), turned into the nested tables ``AgentPreset.with_changes`` applies."""

from __future__ import annotations

import tomllib
from typing import Any

from uav_mujoco.env.actions import ALGORITHMS
from uav_mujoco.errors import ConfigError


def parse_assignment(text: str) -> dict[str, Any]:
    """'hyperparameters.learning_rate=3e-4' -> {'hyperparameters': {'learning_rate': 0.0003}} (TOML values)."""
    if "=" not in text:
        raise ConfigError(f"--set {text!r} is invalid: use KEY=VALUE, e.g. hyperparameters.learning_rate=3e-4")
    key, raw = (part.strip() for part in text.split("=", 1))
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw  # a bare word, e.g. an action mode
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
