"""The configuration of one curriculum run (``RunConfig``, frozen, checked at construction without
touching any file) and the presets it resolves."""

from __future__ import annotations

import json
from dataclasses import dataclass, field, fields
from pathlib import Path

from uav_mujoco.agents.loading import infer_algorithm, resolve_model_path, saved_architecture
from uav_mujoco.agents.preset import ALGORITHMS, AgentPreset
from uav_mujoco.agents.seeds import check_training_seed
from uav_mujoco.env.config import PERMUTATIONS
from uav_mujoco.env.mixture import mixture_parts
from uav_mujoco.errors import ConfigError
from uav_mujoco.scene.config import MAX_UAVS
from uav_mujoco.training import threads
from uav_mujoco.training.run_state import RunFolderError


@dataclass(frozen=True)
class RunConfig:
    """One curriculum run (one or more algorithms, each through the same stages)."""

    algorithms: tuple[str, ...] = ("ppo",)
    stages: tuple[str, ...] = ("perm1", "perm2", "perm3", "perm4", "perm5", "perm6")
    steps_per_stage: int = 100_000
    algorithm_steps: dict[str, int] = field(default_factory=dict)
    """Per-algorithm stage budgets that replace ``steps_per_stage`` for the algorithms they name (PPO needs
    about five times DQN's steps on permutation 1)."""
    advance_threshold: float | None = None
    """Leave a stage early once the evaluation success rate reaches this (None: fixed budget)."""
    start_stage: int = 1
    """1-based stage to start from, without earlier weights (the paper's 'straight to Phase 3' ablation)."""
    freeze_extractor: bool = False
    """Freeze the features extractor after the first stage trained (retrain only the heads)."""
    seed: int = 0
    n_envs: int | None = None
    vec: str = "dummy"
    eval_freq: int = 5_000
    """Stage steps between evaluations; a checkpoint is committed with each (see ``run_state``)."""
    eval_episodes: int = 20
    presets: dict[str, AgentPreset] = field(default_factory=dict)
    """The agent preset of each algorithm (an algorithm it does not name: its paper preset)."""
    record_video: bool = True
    init_from: str | None = None
    """A saved model (zip or policy folder) whose weights start the first stage instead of new ones: a
    rehearsal stage (``perm2+perm6``) after a finished curriculum, or a curriculum continued elsewhere."""
    uavs: int = 1
    """UAVs in each training arena. Above 1 a stage trains in one multi-UAV arena whose every UAV is a slot
    of the vector env (parameter sharing, ``agents/swarm_vec_env.py``; ``n_envs`` is then unused) and its
    evaluations fly that many UAVs (per-UAV figures); a mixture stage cannot."""
    torch_threads: int | str = 1
    """Torch's CPU threads for the whole run. A fixed count makes the run a function of its config and seed
    (floating-point sums depend on the thread count); ``"auto"`` follows the machine's load
    (``threads.ThreadGovernor``) and gives that up."""

    def __post_init__(self) -> None:
        if not self.algorithms:
            raise ConfigError("algorithms=() is invalid: give at least one of " + ", ".join(ALGORITHMS))
        for a in self.algorithms:
            if a not in ALGORITHMS:
                raise ConfigError(f"algorithm={a!r} is invalid: must be one of {', '.join(ALGORITHMS)} or 'all'")
        for s in self.stages:
            mixture_parts(s, tuple(PERMUTATIONS), field="stage")
        if not self.stages:
            raise ConfigError("stages=() is invalid: give at least one permutation")
        for name in ("steps_per_stage", "eval_freq", "eval_episodes"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ConfigError(f"{name}={value!r} is invalid: must be an integer >= 1")
        if not 1 <= self.start_stage <= len(self.stages):
            raise ConfigError(f"start_stage={self.start_stage} is invalid: must be in 1..{len(self.stages)}")
        if self.advance_threshold is not None and not 0 < self.advance_threshold <= 1:
            raise ConfigError(f"advance_threshold={self.advance_threshold} is invalid: must be in (0, 1]")
        if self.vec not in ("dummy", "subproc"):
            raise ConfigError(f"vec={self.vec!r} is invalid: must be 'dummy' or 'subproc'")
        if self.n_envs is not None and (not isinstance(self.n_envs, int) or self.n_envs < 1):
            raise ConfigError(f"n_envs={self.n_envs!r} is invalid: must be an integer >= 1")
        for a, steps in self.algorithm_steps.items():
            if a not in ALGORITHMS:
                raise ConfigError(f"algorithm_steps key {a!r} is invalid: must be one of {', '.join(ALGORITHMS)}")
            if isinstance(steps, bool) or not isinstance(steps, int) or steps < 1:
                raise ConfigError(f"algorithm_steps[{a!r}]={steps!r} is invalid: must be an integer >= 1")
        check_training_seed(self.seed)
        if isinstance(self.uavs, bool) or not isinstance(self.uavs, int) or not 1 <= self.uavs <= MAX_UAVS:
            raise ConfigError(f"uavs={self.uavs!r} is invalid: must be an integer from 1 to {MAX_UAVS}")
        if self.uavs > 1:
            for s in self.stages:
                if "+" in s:
                    raise ConfigError(
                        f"stage={s!r} is invalid with uavs={self.uavs}: a multi-UAV stage flies one permutation"
                    )
        try:
            threads.parse_threads(str(self.torch_threads))
        except ValueError as error:
            raise ConfigError(str(error).replace("--torch-threads", "torch_threads")) from None

    def budget(self, algorithm: str) -> int:
        """Env steps per stage for ``algorithm``."""
        return self.algorithm_steps.get(algorithm, self.steps_per_stage)

    def check_init_from(self) -> None:
        """The ``init_from`` model fits this run: one algorithm, the model's own algorithm and network.
        It reads the model file, so it runs where the run's input enters (the CLI, ``run_curriculum``),
        not at construction."""
        if self.init_from is None:
            return
        source = self.init_from
        if len(self.algorithms) != 1:
            raise ConfigError(
                f"init_from={self.init_from!r} is invalid with algorithms={list(self.algorithms)}: "
                f"a model starts one algorithm's run; give one algorithm"
            )
        try:
            path = resolve_model_path(source)
            algorithm, architecture = infer_algorithm(path), saved_architecture(path)
        except ValueError as error:
            raise ConfigError(f"init_from: {error}") from None
        if algorithm != self.algorithms[0]:
            raise ConfigError(
                f"init_from={self.init_from!r} is a {algorithm} model: it cannot start a "
                f"{self.algorithms[0]} run (use --algo {algorithm})"
            )
        # its weights keep their own network: a [policy] key that asks for another one would be ignored
        policy = self.preset(algorithm).policy
        for key, saved in architecture.items():
            wanted = getattr(policy, key)
            if isinstance(saved, list):
                wanted = list(wanted)
            if wanted != saved:
                raise ConfigError(
                    f"init_from={self.init_from!r} was built with policy.{key}={saved!r}, this run's preset asks "
                    f"policy.{key}={wanted!r}: its weights cannot take another network; set {algorithm}.policy.{key}="
                    f"{saved!r} or start from new weights"
                )

    def preset(self, algorithm: str) -> AgentPreset:
        return self.presets.get(algorithm) or AgentPreset.load(algorithm)

    def to_json(self) -> str:
        raw = {f.name: getattr(self, f.name) for f in fields(self)}
        raw["presets"] = {a: p.to_dict() for a, p in self.presets.items()}
        return json.dumps(raw, indent=2, sort_keys=True)

    @classmethod
    def from_json(cls, text: str, path: str | Path = "config.json") -> "RunConfig":
        """Read a run's config.json; an unreadable or foreign one is a RunFolderError saying so."""
        try:
            raw = json.loads(text)
            raw.pop("checkpoint_freq", None)  # older runs: checkpoints now come with every evaluation
            raw["algorithms"], raw["stages"] = tuple(raw["algorithms"]), tuple(raw["stages"])
            raw["presets"] = {a: AgentPreset.from_dict(p, f"{path} presets.{a}") for a, p in raw["presets"].items()}
            return cls(**raw)
        except (json.JSONDecodeError, KeyError, TypeError, ConfigError) as error:
            raise RunFolderError(
                f"{path} is unreadable ({type(error).__name__}: {error}): it is not the config "
                f"of a run; restore it from command.txt's command or start a new run"
            ) from None


def resolve_presets(
    algorithms, changes_all: dict, changes_by_algo: dict[str, dict], preset_file: str = "tuned"
) -> dict[str, AgentPreset]:
    """Each algorithm's ``preset_file`` preset with the changes for every algorithm, then its own."""
    return {
        a: AgentPreset.load(a, preset_file)
        .with_changes(changes_all, "override")
        .with_changes(changes_by_algo.get(a, {}), f"{a} override")
        for a in algorithms
    }
