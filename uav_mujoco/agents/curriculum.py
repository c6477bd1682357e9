"""Curriculum training through the Table III permutations, carrying weights from stage to stage.

Layout of a run folder::

    RUN/config.json        resolved configuration (every preset value included)
    RUN/command.txt        the command line
    RUN/summary.json       per algorithm and stage: best and final evaluation
    RUN/baselines.json     greedy and A* on the same evaluation episodes, per stage (the plots' levels)
    RUN/plots/run_<metric>.png   every algorithm of the run in one figure per metric
    RUN/<algo>/state.json  progress and the last two committed points (see ``run_state``)
    RUN/<algo>/eval.csv    periodic deterministic evaluations on held-out seeds
    RUN/<algo>/checkpoints/stage<k>_<steps>.zip (+ _vecnormalize.pkl)   the last two committed checkpoints
    RUN/<algo>/stage<k>_<perm>/best_model.zip, final_model.zip (+ vecnormalize.pkl)
    RUN/<algo>/logs/stage<k>_<perm>/   SB3 progress.csv and TensorBoard events
    RUN/<algo>/plots/<algo>_<metric>.png
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.logger import configure
from stable_baselines3.common.vec_env import VecNormalize

from ..atomic import write_bytes_atomic
from ..env_config import PERMUTATIONS
from ..errors import ConfigError
from ..mixture import mixture_parts
from . import threads
from .evaluation import EVAL_SEED_BASE, evaluate, model_policy
from .factory import (
    ALGORITHM_CLASSES,
    build_model,
    freeze_extractor,
    load_to_continue,
    make_vec_env,
    preset_env,
    set_stage_schedule,
)
from .loading import infer_algorithm, resolve_model_path, save_model, saved_architecture, vecnormalize_path
from .plots import plot_curves, plot_run
from .presets import ALGORITHMS, DEFAULT_CONV2_PADDING, load_preset, merge
from .reporting import Reporter, stage_label, stage_line
from .run_state import Progress, RunFolderError
from .seeds import STAGE_SEED_STRIDE, check_training_seed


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
    presets: dict[str, dict[str, Any]] = field(default_factory=dict)
    """Resolved preset per algorithm."""
    record_video: bool = True
    init_from: str | None = None
    """A saved model (zip or policy folder) whose weights start the first stage instead of new ones: a
    rehearsal stage (``perm2+perm6``) after a finished curriculum, or a curriculum continued elsewhere."""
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
        try:
            threads.parse_threads(str(self.torch_threads))
        except ValueError as error:
            raise ConfigError(str(error).replace("--torch-threads", "torch_threads")) from None
        if self.init_from is not None:
            self._check_init_from(self.init_from)

    def budget(self, algorithm: str) -> int:
        """Env steps per stage for ``algorithm``."""
        return self.algorithm_steps.get(algorithm, self.steps_per_stage)

    def _check_init_from(self, source: str) -> None:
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
        policy = self.preset(algorithm).get("policy", {})
        for key, saved in architecture.items():
            wanted = policy.get(key, DEFAULT_CONV2_PADDING if key == "conv2_padding" else saved)
            if isinstance(saved, list):
                wanted = list(wanted)
            if wanted != saved:
                raise ConfigError(
                    f"init_from={self.init_from!r} was built with policy.{key}={saved!r}, this run's preset asks "
                    f"policy.{key}={wanted!r}: its weights cannot take another network; set {algorithm}.policy.{key}="
                    f"{saved!r} or start from new weights"
                )

    def preset(self, algorithm: str) -> dict[str, Any]:
        return self.presets.get(algorithm) or load_preset(algorithm)

    def to_json(self) -> str:
        return json.dumps(asdict(self), indent=2, sort_keys=True)

    @classmethod
    def from_json(cls, text: str, path: str | Path = "config.json") -> "RunConfig":
        """Read a run's config.json; an unreadable or foreign one is a RunFolderError saying so."""
        try:
            raw = json.loads(text)
            raw.pop("checkpoint_freq", None)  # older runs: checkpoints now come with every evaluation
            raw["algorithms"], raw["stages"] = tuple(raw["algorithms"]), tuple(raw["stages"])
            return cls(**raw)
        except (json.JSONDecodeError, KeyError, TypeError) as error:
            raise RunFolderError(
                f"{path} is unreadable ({type(error).__name__}: {error}): it is not the config "
                f"of a run; restore it from command.txt's command or start a new run"
            ) from None


def resolve_presets(
    algorithms, changes_all: dict, changes_by_algo: dict[str, dict], variant: str = "tuned"
) -> dict[str, dict]:
    out = {}
    for a in algorithms:
        base = load_preset(a, variant)
        preset = merge(base, changes_all, "override") if changes_all else base
        if changes_by_algo.get(a):
            preset = merge(preset, changes_by_algo[a], f"{a} override")
        out[a] = preset
    return out


# -- the stage loop ---------------------------------------------------------------------------------
class StageCallback(BaseCallback):
    """Evaluations at every ``eval_freq`` stage steps, each committed with a checkpoint; early advance."""

    def __init__(self, runner: "AlgorithmRun", stage: int, permutation: str, stage_start: int):
        super().__init__()
        self.runner, self.stage, self.permutation, self.stage_start = runner, stage, permutation, stage_start

    def _on_step(self) -> bool:
        progress = self.runner.progress
        self.runner.reporter.advance(self.model.num_timesteps - self.stage_start)
        changed = threads.poll()
        if changed is not None:
            self.runner.reporter.line(f"torch threads: {changed} (other processes' load changed)")
        if self.model.num_timesteps - self.stage_start < progress.state.next_eval:
            return True
        row = self.runner.evaluate(self.model, self.training_env, self.stage, self.permutation, self.stage_start)
        for key in (
            "success_rate",
            "collision_rate",
            "static_collision_rate",
            "dynamic_collision_rate",
            "mean_path_length",
            "spl",
        ):
            self.logger.record(f"eval/{key}", row[key])
        return not self.runner.threshold_reached(self.stage)


class AlgorithmRun:
    """Trains one algorithm through the stages of a RunConfig, inside ``folder``."""

    def __init__(self, config: RunConfig, algorithm: str, folder: Path, reporter: Reporter | None = None):
        self.config, self.algorithm, self.folder = config, algorithm, Path(folder)
        self.preset = config.preset(algorithm)
        self.reporter = reporter or Reporter(bar=False)
        self.progress = Progress(self.folder)

    @property
    def rows(self) -> list[dict]:
        return self.progress.rows

    def stage_dir(self, k: int) -> Path:
        return self.folder / f"stage{k + 1}_{self.config.stages[k]}"

    # -- evaluation ----------------------------------------------------------------------------------
    def _evaluate_row(self, model, venv, k: int, permutation: str, stage_start: int) -> dict:
        env = preset_env(permutation, self.preset)
        vecnorm = venv if isinstance(venv, VecNormalize) else None
        result = evaluate(model_policy(model, vecnorm), env, self.config.eval_episodes, EVAL_SEED_BASE)
        env.close()
        return {
            "algorithm": self.algorithm,
            "stage": k + 1,
            "permutation": permutation,
            "timesteps": model.num_timesteps,
            "stage_timesteps": model.num_timesteps - stage_start,
            "wall_time": round(self.progress.wall_time(), 1),
            **result.as_dict(),
        }

    def _update_best(self, model, venv, k: int, row: dict) -> None:
        best = self.progress.state.best
        if row["success_rate"] > best.get(str(k), -1.0):
            best[str(k)] = row["success_rate"]
            save_model(model, self.stage_dir(k) / "best_model.zip", venv)
        self.reporter.evaluation(self.label(k), row, self.config.budget(self.algorithm), best[str(k)])

    def label(self, k: int) -> str:
        return stage_label(self.algorithm, self.config.stages[k], k, len(self.config.stages))

    def evaluate(self, model, venv, k: int, permutation: str, stage_start: int) -> dict:
        """A periodic evaluation, committed together with a checkpoint (see ``run_state``)."""
        row = self._evaluate_row(model, venv, k, permutation, stage_start)
        self._update_best(model, venv, k, row)
        state = self.progress.state
        due = state.next_eval
        while due <= model.num_timesteps - stage_start:
            due += self.config.eval_freq
        self.progress.record(row, lambda path: save_model(model, path, venv), model.num_timesteps, due)
        return row

    def threshold_reached(self, k: int) -> bool:
        t = self.config.advance_threshold
        return t is not None and any(int(r["stage"]) == k + 1 and float(r["success_rate"]) >= t for r in self.rows)

    # -- stages --------------------------------------------------------------------------------------
    def _load(self, path: Path, venv, rebase: bool = False):
        """A saved model on ``venv`` with its VecNormalize statistics; ``rebase``: under this run's
        hyperparameters instead of the ones stored with it (a model from another run)."""
        if rebase:
            model = load_to_continue(self.preset, path, venv)
        else:
            model = ALGORITHM_CLASSES[self.algorithm].load(path, env=venv, device="cpu")
        stats = vecnormalize_path(path)
        if isinstance(venv, VecNormalize) and stats.exists():
            saved = VecNormalize.load(str(stats), venv.venv)
            venv.ret_rms = saved.ret_rms
            if saved.norm_obs:
                venv.obs_rms = saved.obs_rms
        return model

    def _load_initial(self, venv):
        """The ``init_from`` model on this run's envs; a model of other spaces is refused, saying why."""
        path = resolve_model_path(str(self.config.init_from))
        try:
            return self._load(path, venv, rebase=True)
        except ValueError as error:  # SB3: "Observation spaces do not match" and the like
            raise ConfigError(
                f"init_from={self.config.init_from!r} does not fit this run's {self.algorithm} envs ({error}): "
                f"train with the map_channels and env settings it was trained with (its policy.json)"
            ) from None

    def run(self) -> list[dict]:
        cfg = self.config
        first = cfg.start_stage - 1
        for k in range(first, len(cfg.stages)):
            if k in self.progress.state.done:
                continue
            self._run_stage(k, first)
        self.plot()
        return self.rows

    def _start_model(self, k: int, venv):
        """(model, stage_start): resumed inside stage k, carried from the previous stage, or new."""
        state = self.progress.state
        if state.current == k:
            model = self.progress.resume_point(lambda path: self._load(path, venv))
            if model is not None:
                return model, state.stage_start
        previous = [j for j in state.done if j < k]
        if previous:
            model = self._load(self.stage_dir(max(previous)) / "final_model.zip", venv)
        elif self.config.init_from is not None:
            model = self._load_initial(venv)
        else:
            model = build_model(self.preset, venv, self.config.seed)
        # a new stage, or one whose checkpoints are all unreadable (its rows are dropped with them)
        self.progress.begin_stage(k, model.num_timesteps, self.config.eval_freq)
        return model, model.num_timesteps

    def _set_schedule(self, model, k: int, first: int) -> None:
        """The stage's gradient steps per ``train_freq`` (``factory.stage_gradient_steps``), whichever way
        the model came (new, carried, resumed or ``init_from``: a loaded model holds its saved value)."""
        steps = set_stage_schedule(model, self.preset, continued=k > first or self.config.init_from is not None)
        hyper = self.preset["hyperparameters"]
        if steps is not None and steps != int(hyper["gradient_steps"]):
            self.reporter.line(
                f"{self.label(k)}: {steps} gradient steps every {hyper['train_freq']} env steps "
                f"(from trained weights: hyperparameters.gradient_steps_continued)"
            )

    def _run_stage(self, k: int, first: int) -> None:
        cfg, perm = self.config, self.config.stages[k]
        venv = make_vec_env(perm, self.preset, cfg.seed + STAGE_SEED_STRIDE * k, cfg.n_envs, cfg.vec)
        model, stage_start = self._start_model(k, venv)
        self._set_schedule(model, k, first)
        self.progress.clean_after_resume()
        if cfg.freeze_extractor and k > first:
            freeze_extractor(model)
        model.set_logger(configure(str(self.folder / "logs" / self.stage_dir(k).name), ["csv", "tensorboard"]))
        budget = cfg.budget(self.algorithm)
        remaining = budget - (model.num_timesteps - stage_start)
        callback = StageCallback(self, k, perm, stage_start)
        wall_start = self.progress.wall_time()
        if remaining > 0 and not self.threshold_reached(k):
            self.reporter.start_stage(self.label(k), budget, model.num_timesteps - stage_start)
            model.learn(
                total_timesteps=remaining,
                reset_num_timesteps=False,
                callback=callback,
                log_interval=1 if self.algorithm == "ppo" else 10,
            )
            self.reporter.close_bar()
        last = self.rows[-1] if self.rows else None
        if last is None or int(last["stage"]) != k + 1 or int(last["timesteps"]) != model.num_timesteps:
            row = self._evaluate_row(model, venv, k, perm, stage_start)  # the stage's closing evaluation
            self._update_best(model, venv, k, row)
            self.progress.append_row(row)
        save_model(model, self.stage_dir(k) / "final_model.zip", venv)
        if cfg.record_video:
            self._record(model, venv, k, perm)
        self.progress.finish_stage(k)
        venv.close()
        self.plot()
        reason = f"success reached {cfg.advance_threshold:g}" if self.threshold_reached(k) else "budget spent"
        self.reporter.line(
            stage_line(
                self.label(k),
                self.rows[-1],
                self.progress.state.best.get(str(k), 0.0),
                self.progress.wall_time() - wall_start,
                reason,
            )
        )

    def _record(self, model, venv, k: int, perm: str) -> None:
        try:
            from ..videos import record_policy_video
        except ImportError:
            return
        vecnorm = venv if isinstance(venv, VecNormalize) else None
        record_policy_video(
            model_policy(model, vecnorm),
            preset_env(perm, self.preset),
            self.stage_dir(k) / "rollout.mp4",
            seed=EVAL_SEED_BASE,
        )

    def plot(self) -> None:
        if self.rows:
            plot_curves(self.rows, self.folder / "plots", self.algorithm)


def run_curriculum(
    config: RunConfig, run_dir: str | Path, command: str = "", progress_bar: bool = True
) -> dict[str, list[dict]]:
    """Train each algorithm of ``config`` in ``run_dir``/<algo>; resumes whatever the folder already holds."""
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    if not (run_dir / "config.json").exists():
        write_bytes_atomic(run_dir / "config.json", config.to_json().encode())
        write_bytes_atomic(run_dir / "command.txt", (command + "\n").encode())
    reporter = Reporter(bar=progress_bar)
    results = {}
    for algorithm in config.algorithms:
        results[algorithm] = AlgorithmRun(config, algorithm, run_dir / algorithm, reporter).run()
    write_bytes_atomic(run_dir / "summary.json", json.dumps(summarise(results), indent=2).encode())
    references = reference_levels(config, run_dir)
    plot_run(results, run_dir / "plots", references, title=run_dir.name)
    return results


REFERENCE_BASELINES = ("greedy", "astar")


def reference_levels(config: RunConfig, run_dir: Path) -> dict:
    """The greedy and A* baselines on the trainer's own evaluation episodes of every stage, computed once
    per run (``RUN/baselines.json``): the levels the run's plots draw."""
    path = run_dir / "baselines.json"
    if path.exists():
        return json.loads(path.read_text())
    from ..baselines import make_baseline
    from ..nav_env import make_env

    levels: dict = {}
    for perm in config.stages:
        for name in REFERENCE_BASELINES:
            env = make_env(perm)
            policy = make_baseline(name, env)
            result = evaluate(policy, env, config.eval_episodes, EVAL_SEED_BASE, policy.reset)
            env.close()
            levels.setdefault(perm, {})[name] = result.as_dict()
    write_bytes_atomic(path, json.dumps(levels, indent=2).encode())
    return levels


def summarise(results: dict[str, list[dict]]) -> dict:
    """Per algorithm and stage: the final and the best evaluation success, and the final row."""
    out: dict[str, dict] = {}
    for algorithm, rows in results.items():
        per_stage: dict[str, dict] = {}
        for row in rows:
            key = f"stage{row['stage']}_{row['permutation']}"
            entry = per_stage.setdefault(key, {"best_success_rate": 0.0})
            entry["best_success_rate"] = max(entry["best_success_rate"], float(row["success_rate"]))
            entry["final"] = {k: _number(k, v) for k, v in row.items()}
        out[algorithm] = per_stage
    return out


_COUNTS = ("stage", "timesteps", "stage_timesteps", "episodes")


def _number(key: str, value):
    """Counts as integers, rates and lengths as floats, names as they are (CSV gives strings)."""
    if key in ("algorithm", "permutation"):
        return value
    return int(float(value)) if key in _COUNTS else float(value)
