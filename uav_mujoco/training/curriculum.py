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
from pathlib import Path
from typing import Any

from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.logger import configure
from stable_baselines3.common.vec_env import VecNormalize

from uav_mujoco.agents.evaluation import EVAL_SEED_BASE, evaluate, model_policy
from uav_mujoco.agents.factory import (
    ALGORITHM_CLASSES,
    build_model,
    freeze_extractor,
    load_to_continue,
    make_vec_env,
    set_stage_schedule,
)
from uav_mujoco.agents.loading import model_record, resolve_model_path, restore_statistics, save_model
from uav_mujoco.agents.seeds import STAGE_SEED_STRIDE
from uav_mujoco.agents.terms import terms_of
from uav_mujoco.agents.widen import load_widened
from uav_mujoco.atomic import write_bytes_atomic
from uav_mujoco.errors import ConfigError
from uav_mujoco.training import threads
from uav_mujoco.training.plots import plot_curves, plot_run
from uav_mujoco.training.reporting import Reporter, stage_label, stage_line
from uav_mujoco.training.run_config import RunConfig
from uav_mujoco.training.run_state import EVAL_COLUMNS, Progress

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
        vecnorm = venv if isinstance(venv, VecNormalize) else None
        policy = model_policy(model, vecnorm)
        result: Any
        if self.config.uavs > 1:  # per-UAV figures of the stage's own arena size, one shared model
            from uav_mujoco.multi import MultiUavEnv
            from uav_mujoco.multi.evaluation import evaluate_swarm, shared_policy

            swarm = MultiUavEnv(self.preset.env_config(permutation), n_uavs=self.config.uavs)
            result = evaluate_swarm(shared_policy(policy), swarm, self.config.eval_episodes, EVAL_SEED_BASE)
            swarm.close()
        else:
            env = self.preset.make_env(permutation)
            result = evaluate(policy, env, self.config.eval_episodes, EVAL_SEED_BASE)
            env.close()
        return {
            "algorithm": self.algorithm,
            "stage": k + 1,
            "permutation": permutation,
            "timesteps": model.num_timesteps,
            "stage_timesteps": model.num_timesteps - stage_start,
            "wall_time": round(self.progress.wall_time(), 1),
            **{key: value for key, value in result.as_dict().items() if key in EVAL_COLUMNS},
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
            model = load_to_continue(self.preset, path, venv, self.config.seed)
        else:
            # a model of this run: the zip holds no terms (agents/terms), the run's preset gives them
            model = ALGORITHM_CLASSES[self.algorithm].load(path, env=venv, device="cpu", terms=terms_of(self.preset))
        restore_statistics(path, venv)
        return model

    def _load_initial(self, venv):
        """The ``init_from`` model on this run's envs; a model of other spaces is refused, saying why."""
        path = resolve_model_path(str(self.config.init_from))
        try:
            build = lambda v: build_model(self.preset, v, self.config.seed)  # noqa: E731
            _, record, source = model_record(path, self.algorithm)
            channels = (source.map_channels if record else None), self.preset.map_channels
            widened = load_widened(path, venv, build, ALGORITHM_CLASSES[self.algorithm], *channels)
            if widened is None:
                return self._load(path, venv, rebase=True)
            self.reporter.line(
                f"init_from: the observation adds {', '.join(widened[1])}; the new inputs' weights start at zero "
                f"(uav_mujoco/agents/widen.py)"
            )
            restore_statistics(path, venv)
            return widened[0]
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
        hyper = self.preset.hyperparameters
        if steps is not None and steps != getattr(hyper, "gradient_steps", None):
            self.reporter.line(
                f"{self.label(k)}: {steps} gradient steps every {getattr(hyper, 'train_freq', '?')} env steps "
                f"(from trained weights: hyperparameters.gradient_steps_continued)"
            )

    def _run_stage(self, k: int, first: int) -> None:
        cfg, perm = self.config, self.config.stages[k]
        venv = make_vec_env(perm, self.preset, cfg.seed + STAGE_SEED_STRIDE * k, cfg.n_envs, cfg.vec, cfg.uavs)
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
            from uav_mujoco.render.videos import record_policy_video
        except ImportError:
            return
        vecnorm = venv if isinstance(venv, VecNormalize) else None
        record_policy_video(
            model_policy(model, vecnorm),
            self.preset.make_env(perm),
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
    config.check_init_from()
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
    from uav_mujoco.env.baselines import make_baseline
    from uav_mujoco.env.nav_env import make_env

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
            entry["final"] = {k: _number(k, v) for k, v in row.items() if v != ""}  # "": a multi-UAV column
        out[algorithm] = per_stage
    return out


_COUNTS = ("stage", "timesteps", "stage_timesteps", "episodes")


def _number(key: str, value):
    """Counts as integers, rates and lengths as floats, names as they are (CSV gives strings)."""
    if key in ("algorithm", "permutation"):
        return value
    return int(float(value)) if key in _COUNTS else float(value)
