"""Recipes: every phase of a committed policy's training, in order, in one TOML file.

A recipe names one algorithm, its preset file (``paper`` or ``tuned``), a seed, the torch thread count,
overrides for every phase, and its phases in order (``[[phase]]``): each is a curriculum run
(``RunConfig``) through its stages, the first phase from new weights and every later one from the
previous phase's final model (a rehearsal, a mixture, a fine-tuning with other reward scales)::

    algorithm = "dqn"
    preset = "tuned"
    seed = 0
    torch_threads = 1
    [overrides]                       # preset keys changed in every phase
    map_channels = ["occupancy", "visited"]

    [[phase]]
    name = "curriculum"
    stages = ["perm1", "perm2", "perm3", "perm4", "perm5", "perm6"]
    steps_per_stage = 60000
    advance_threshold = 0.9
    eval_freq = 5000
    eval_episodes = 20

    [[phase]]
    name = "rehearsal"
    stages = ["perm2+perm3+perm4+perm5+perm5+perm6+perm6"]
    steps_per_stage = 80000
    [phase.overrides]                 # on top of [overrides], for this phase only
    reward_scales = { step = -0.2 }

Every phase's ``RunConfig`` is built (and so checked) when the recipe loads: an unknown key, phase field,
permutation or preset value is a ``ConfigError`` naming it before anything trains. ``recipe_run`` runs
one in a folder.
"""

from __future__ import annotations

import hashlib
import tomllib
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from uav_mujoco.agents.overrides import deep_update
from uav_mujoco.agents.preset import ALGORITHMS, PRESET_FILES, AgentPreset
from uav_mujoco.agents.pretrained import NAMED_ALGORITHMS
from uav_mujoco.errors import ConfigError
from uav_mujoco.training.run_config import RunConfig

RECIPE_KEYS = ("algorithm", "preset", "seed", "torch_threads", "description", "start_from", "overrides", "phase")
SMOKE_EVAL_EPISODES = 5
"""Episodes per evaluation in a capped (smoke-test) recipe run."""
PHASE_KEYS = (
    "name",
    "stages",
    "steps_per_stage",
    "advance_threshold",
    "eval_freq",
    "eval_episodes",
    "freeze_extractor",
    "uavs",
    "overrides",
)


@dataclass(frozen=True)
class Phase:
    """One curriculum run of a recipe."""

    name: str
    stages: tuple[str, ...]
    steps_per_stage: int
    advance_threshold: float | None = None
    eval_freq: int = 5_000
    eval_episodes: int = 20
    freeze_extractor: bool = False
    uavs: int = 1
    """UAVs per training arena (``RunConfig.uavs``): above 1, a multi-UAV phase with one shared model."""
    overrides: dict[str, Any] = field(default_factory=dict)
    """Preset changes for this phase, applied on top of the recipe's ``overrides``."""


@dataclass(frozen=True)
class Recipe:
    """A committed policy's training, phase by phase (module doc)."""

    name: str
    """The file's stem: ``training/recipes/dqn.toml`` is recipe ``dqn``."""
    algorithm: str
    preset_file: str
    seed: int
    torch_threads: int | str
    phases: tuple[Phase, ...]
    overrides: dict[str, Any] = field(default_factory=dict)
    description: str = ""
    sha256: str = ""
    """Hash of the recipe file's bytes (what a policy.json names)."""
    start_from: str | None = None
    """A committed policy (``results/policies/<name>``, of the recipe's algorithm) whose weights start the first
    phase instead of new ones; None: new weights."""
    cap_steps: int | None = None
    """Smoke test (``capped``): every stage at most this many steps, evaluations as often and of at most
    ``SMOKE_EVAL_EPISODES`` episodes; None: as written."""

    def __post_init__(self) -> None:
        if not self.phases:
            raise ConfigError(f"recipe {self.name!r} has no [[phase]]: give at least one")
        names = [p.name for p in self.phases]
        duplicates = sorted({n for n in names if names.count(n) > 1})
        if duplicates:
            raise ConfigError(f"recipe {self.name!r}: phase name {duplicates[0]!r} is used twice; names must differ")
        starts = [name for name, algorithm in NAMED_ALGORITHMS.items() if algorithm == self.algorithm]
        if self.start_from is not None and self.start_from not in starts:
            raise ConfigError(
                f"recipe {self.name!r} start_from={self.start_from!r} is invalid: a {self.algorithm} recipe starts "
                f"from a committed {self.algorithm} policy ({', '.join(map(repr, starts))}) or from new weights "
                f"(no start_from)"
            )
        for k in range(len(self.phases)):
            self.run_config(k)  # each phase's own checks, before anything trains

    def preset(self, k: int) -> AgentPreset:
        """The agent preset of phase ``k`` (0-based): the preset file, the recipe's and the phase's overrides."""
        where = f"recipe {self.name!r}"
        preset = AgentPreset.load(self.algorithm, self.preset_file).with_changes(self.overrides, f"{where} [overrides]")
        return preset.with_changes(self.phases[k].overrides, f"{where} phase {self.phases[k].name!r} overrides")

    def run_config(self, k: int, init_from: str | None = None) -> RunConfig:
        """Phase ``k`` as a curriculum run; later phases start from ``init_from`` (the previous phase's model)."""
        phase = self.phases[k]
        steps, every, episodes = phase.steps_per_stage, phase.eval_freq, phase.eval_episodes
        if self.cap_steps is not None:
            steps, every = min(steps, self.cap_steps), min(every, self.cap_steps)
            episodes = min(episodes, SMOKE_EVAL_EPISODES)
        try:
            return RunConfig(
                algorithms=(self.algorithm,),
                stages=phase.stages,
                steps_per_stage=steps,
                advance_threshold=phase.advance_threshold,
                freeze_extractor=phase.freeze_extractor,
                seed=self.seed,
                eval_freq=every,
                eval_episodes=episodes,
                presets={self.algorithm: self.preset(k)},
                record_video=False,
                init_from=init_from,
                torch_threads=self.torch_threads,
                uavs=phase.uavs,
            )
        except ConfigError as error:
            raise ConfigError(f"recipe {self.name!r} phase {phase.name!r}: {error}") from None

    def capped(self, steps: int) -> "Recipe":
        """The same recipe with every stage at most ``steps`` long (a smoke test; not the recipe's policy)."""
        if isinstance(steps, bool) or not isinstance(steps, int) or steps < 1:
            raise ConfigError(f"cap_steps={steps!r} is invalid: must be an integer >= 1")
        return replace(self, cap_steps=steps)


def parse_recipe(text: str, name: str) -> Recipe:
    """A recipe from TOML text; ``name`` is what errors and the policy call it."""
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise ConfigError(f"recipe {name!r} is not valid TOML: {error}") from None
    _known(raw, RECIPE_KEYS, f"recipe {name!r} key")
    algorithm = raw.get("algorithm")
    if algorithm not in ALGORITHMS:
        raise ConfigError(f"recipe {name!r} algorithm={algorithm!r} is invalid: must be one of {', '.join(ALGORITHMS)}")
    preset_file = raw.get("preset", "tuned")
    if preset_file not in PRESET_FILES:
        allowed = ", ".join(PRESET_FILES)
        raise ConfigError(f"recipe {name!r} preset={preset_file!r} is invalid: must be one of {allowed}")
    phases = raw.get("phase", [])
    if not isinstance(phases, list):
        raise ConfigError(f"recipe {name!r}: 'phase' must be an array of tables, written [[phase]]")
    return Recipe(
        name=name,
        algorithm=algorithm,
        preset_file=preset_file,
        seed=raw.get("seed", 0),
        torch_threads=raw.get("torch_threads", 1),
        phases=tuple(_phase(p, k, name) for k, p in enumerate(phases)),
        overrides=_table(raw.get("overrides", {}), f"recipe {name!r} overrides"),
        description=str(raw.get("description", "")),
        start_from=raw.get("start_from"),
        sha256=hashlib.sha256(text.encode()).hexdigest(),
    )


def load_recipe(path: str | Path) -> Recipe:
    """The recipe in a TOML file; a missing file is a ConfigError naming the recipes beside it."""
    path = Path(path)
    if not path.is_file():
        beside = sorted(p.stem for p in path.parent.glob("*.toml")) if path.parent.is_dir() else []
        known = f"; recipes in {path.parent}: {', '.join(beside)}" if beside else ""
        raise ConfigError(f"recipe={str(path)!r} is invalid: no such file{known}")
    return parse_recipe(path.read_text(), path.stem)


def _phase(raw: Any, k: int, recipe: str) -> Phase:
    where = f"recipe {recipe!r} phase {k + 1}"
    if not isinstance(raw, dict):
        raise ConfigError(f"{where} must be a table")
    _known(raw, PHASE_KEYS, f"{where} key")
    for required in ("name", "stages", "steps_per_stage"):
        if required not in raw:
            raise ConfigError(f"{where} needs {required!r}")
    stages = raw["stages"]
    if isinstance(stages, str) or not isinstance(stages, list) or not all(isinstance(s, str) for s in stages):
        raise ConfigError(f"{where} stages={stages!r} is invalid: must be a list of permutation names")
    return Phase(
        name=str(raw["name"]),
        stages=tuple(stages),
        steps_per_stage=raw["steps_per_stage"],
        advance_threshold=raw.get("advance_threshold"),
        eval_freq=raw.get("eval_freq", 5_000),
        eval_episodes=raw.get("eval_episodes", 20),
        freeze_extractor=bool(raw.get("freeze_extractor", False)),
        uavs=raw.get("uavs", 1),
        overrides=_table(raw.get("overrides", {}), f"{where} overrides"),
    )


def _table(value: Any, where: str) -> dict[str, Any]:
    if not isinstance(value, dict):
        raise ConfigError(f"{where} must be a table of preset keys")
    out: dict[str, Any] = {}
    deep_update(out, value)
    return out


def _known(raw: dict, allowed: tuple[str, ...], where: str) -> None:
    unknown = sorted(set(raw) - set(allowed))
    if unknown:
        raise ConfigError(f"{where} {unknown[0]!r} is invalid: valid keys are {', '.join(allowed)}")
