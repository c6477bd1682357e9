"""A sweep of curriculum runs: algorithms x presets x named overrides x seeds, read from TOML and checked.

Each trial is one ordinary ``training/run_curriculum.py`` run with its own run folder, so it can be
inspected, resumed, evaluated and recorded alone. Example (``sweeps/three_seeds.toml``)::

    name = "three_seeds"
    algorithms = ["ppo", "dqn", "ddpg"]
    presets = ["tuned"]
    seeds = [0, 1, 2]
    stages = ["perm1", "perm2"]
    steps_per_stage = 16000
    advance_threshold = 0.9
    eval_freq = 4000
    eval_episodes = 20

    [overrides]                      # named lists of --set assignments; omitted: one empty set "base"
    visited = ['map_channels=["occupancy","visited"]']
"""

from __future__ import annotations

import itertools
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from uav_mujoco.agents.overrides import parse_assignment
from uav_mujoco.agents.preset import ALGORITHMS, PRESET_FILES
from uav_mujoco.env.config import PERMUTATIONS
from uav_mujoco.env.mixture import MIXTURE_SEPARATOR, unknown_part
from uav_mujoco.errors import ConfigError

NAME = re.compile(r"^[A-Za-z0-9_.-]+$")
FIELDS = (
    "name",
    "algorithms",
    "presets",
    "seeds",
    "stages",
    "steps_per_stage",
    "advance_threshold",
    "eval_freq",
    "eval_episodes",
    "overrides",
    "max_concurrent",
)


def _fail(field_name: str, value: Any, allowed: str) -> None:
    raise ConfigError(f"sweep {field_name}={value!r} is invalid: {allowed}")


@dataclass(frozen=True)
class Trial:
    """One curriculum run of a sweep."""

    algorithm: str
    preset: str
    override: str
    seed: int

    @property
    def name(self) -> str:
        return f"{self.algorithm}-{self.preset}-{self.override}-s{self.seed}"

    def run_dir(self, sweep_folder: str | Path) -> Path:
        """The trial's curriculum run folder inside the sweep folder."""
        return Path(sweep_folder) / "trials" / self.name


@dataclass(frozen=True)
class SweepConfig:
    name: str
    algorithms: tuple[str, ...]
    seeds: tuple[int, ...]
    presets: tuple[str, ...] = ("tuned",)
    stages: tuple[str, ...] = ("perm1", "perm2")
    steps_per_stage: int = 16_000
    advance_threshold: float | None = 0.9
    eval_freq: int = 4_000
    eval_episodes: int = 20
    overrides: dict[str, tuple[str, ...]] = field(default_factory=lambda: {"base": ()})
    max_concurrent: int | None = None
    """Trials at once (default: one per CPU Ray sees)."""

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not NAME.match(self.name):
            _fail("name", self.name, "must be letters, digits, '_', '-' or '.'")
        _check_list("algorithms", self.algorithms, ALGORITHMS)
        _check_list("presets", self.presets, PRESET_FILES)
        _check_list("stages", self.stages, tuple(PERMUTATIONS), mixtures=True)
        if not self.seeds or not all(isinstance(s, int) and not isinstance(s, bool) and s >= 0 for s in self.seeds):
            _fail("seeds", list(self.seeds), "must be a non-empty list of integers >= 0")
        if len(set(self.seeds)) != len(self.seeds):
            _fail("seeds", list(self.seeds), "must not repeat")
        for name in ("steps_per_stage", "eval_freq", "eval_episodes"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                _fail(name, value, "must be an integer >= 1")
        t = self.advance_threshold
        if t is not None and (isinstance(t, bool) or not isinstance(t, (int, float)) or not 0 < t <= 1):
            _fail("advance_threshold", t, "must be a number in (0, 1] (or left out for fixed budgets)")
        m = self.max_concurrent
        if m is not None and (isinstance(m, bool) or not isinstance(m, int) or m < 1):
            _fail("max_concurrent", m, "must be an integer >= 1")
        if not self.overrides:
            _fail("overrides", self.overrides, "needs at least one named list of --set assignments")
        for key, assignments in self.overrides.items():
            if not NAME.match(key):
                _fail(f"overrides.{key}", key, "names must be letters, digits, '_', '-' or '.'")
            for text in assignments:
                if not isinstance(text, str):
                    _fail(f"overrides.{key}", list(assignments), "must be a list of 'KEY=VALUE' strings")
                parse_assignment(text)  # raises with the --set syntax when malformed

    def trials(self) -> list[Trial]:
        grid = itertools.product(self.algorithms, self.presets, self.overrides, self.seeds)
        return [Trial(a, p, o, s) for a, p, o, s in grid]

    def command(self, trial: Trial, run_dir: Path) -> list[str]:
        """The run_curriculum.py arguments of ``trial`` (a new run in ``run_dir``)."""
        args = [
            "--algo",
            trial.algorithm,
            "--preset",
            trial.preset,
            "--seed",
            str(trial.seed),
            "--stages",
            ",".join(self.stages),
            "--steps-per-stage",
            str(self.steps_per_stage),
            "--eval-freq",
            str(self.eval_freq),
            "--eval-episodes",
            str(self.eval_episodes),
            "--run-dir",
            str(run_dir),
            "--no-progress",
            "--no-video",
            "--torch-threads",
            "1",
            "--map-channels",
            "occupancy",  # the paper's map unless an override sets map_channels
            "--no-compare",
            "--advance-threshold",
            str(self.advance_threshold if self.advance_threshold is not None else 0),  # 0: every budget spent
        ]
        for text in self.overrides[trial.override]:
            args += ["--set", text]
        return args

    def to_dict(self) -> dict[str, Any]:
        return {name: (list(v) if isinstance(v, tuple) else v) for name, v in self.__dict__.items()} | {
            "overrides": {k: list(v) for k, v in self.overrides.items()}
        }


def _check_list(name: str, values: Any, allowed: tuple[str, ...], mixtures: bool = False) -> None:
    """A non-empty list of distinct ``allowed`` names (with ``mixtures``, also names such as 'perm2+perm6')."""
    if not isinstance(values, (list, tuple)) or not values:
        _fail(name, values, f"must be a non-empty list of {', '.join(allowed)}")
    bad = [v for v in values if (unknown_part(v, allowed) is not None if mixtures else v not in allowed)]
    if bad:
        joined = f", or several joined with '{MIXTURE_SEPARATOR}'" if mixtures else ""
        _fail(name, list(values), f"{bad[0]!r} is not one of {', '.join(allowed)}{joined}")
    if len(set(values)) != len(values):
        _fail(name, list(values), "must not repeat")


def load_sweep(path: str | Path) -> SweepConfig:
    """A SweepConfig from a TOML file; every problem is a ConfigError naming the field."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise ConfigError(f"sweep file {str(path)!r} does not exist") from None
    except tomllib.TOMLDecodeError as error:
        raise ConfigError(f"sweep file {str(path)!r} is not valid TOML: {error}") from None
    return sweep_from_dict(data)


def sweep_from_dict(data: dict[str, Any]) -> SweepConfig:
    unknown = sorted(set(data) - set(FIELDS))
    if unknown:
        _fail(unknown[0], data[unknown[0]], f"unknown field; valid fields are {', '.join(FIELDS)}")
    for required in ("name", "algorithms", "seeds"):
        if required not in data:
            raise ConfigError(f"sweep field {required!r} is missing (needed: name, algorithms, seeds)")
    kwargs = dict(data)
    for name in ("algorithms", "presets", "seeds", "stages"):
        if name in kwargs and isinstance(kwargs[name], list):
            kwargs[name] = tuple(kwargs[name])
    if "overrides" in kwargs:
        overrides = kwargs["overrides"]
        if not isinstance(overrides, dict) or not all(isinstance(v, list) for v in overrides.values()):
            _fail("overrides", overrides, "must be a table of named lists of 'KEY=VALUE' strings")
        kwargs["overrides"] = {k: tuple(v) for k, v in overrides.items()}
    return SweepConfig(**kwargs)
