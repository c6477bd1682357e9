"""Curriculum training through the Table III permutations, carrying weights from stage to stage.

Layout of a run folder::

    RUN/config.json        resolved configuration (every preset value included)
    RUN/command.txt        the command line
    RUN/<algo>/state.json  progress: finished stages, where the current stage started
    RUN/<algo>/eval.csv    periodic deterministic evaluations on held-out seeds
    RUN/<algo>/checkpoints/stage<k>_last.zip (+ _vecnormalize.pkl)   the stage's latest checkpoint
    RUN/<algo>/stage<k>_<perm>/best_model.zip, final_model.zip (+ vecnormalize.pkl)
    RUN/<algo>/logs/stage<k>_<perm>/   SB3 progress.csv and TensorBoard events
    RUN/<algo>/plots/<algo>_<metric>.png
"""
from __future__ import annotations

import csv
import io
import json
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.logger import configure
from stable_baselines3.common.vec_env import VecNormalize

from ..atomic import atomic_path, write_bytes_atomic
from ..env_config import PERMUTATIONS
from ..errors import ConfigError
from ..nav_env import make_env
from .evaluation import EVAL_SEED_BASE, evaluate, model_policy
from .factory import ALGORITHM_CLASSES, build_model, freeze_extractor, make_vec_env
from .plots import plot_curves
from .presets import ALGORITHMS, load_preset, merge

EVAL_COLUMNS = ["algorithm", "stage", "permutation", "timesteps", "stage_timesteps", "wall_time", "episodes",
                "success_rate", "collision_rate", "static_collision_rate", "dynamic_collision_rate",
                "timeout_rate", "mean_path_length", "mean_success_path_length", "mean_optimal_length", "spl",
                "mean_return", "mean_steps"]


@dataclass(frozen=True)
class RunConfig:
    """One curriculum run (one or more algorithms, each through the same stages)."""

    algorithms: tuple[str, ...] = ("ppo",)
    stages: tuple[str, ...] = ("perm1", "perm2", "perm3", "perm4", "perm5", "perm6")
    steps_per_stage: int = 100_000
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
    eval_episodes: int = 20
    checkpoint_freq: int = 10_000
    presets: dict[str, dict[str, Any]] = field(default_factory=dict)
    """Resolved preset per algorithm."""
    record_video: bool = True

    def __post_init__(self) -> None:
        if not self.algorithms:
            raise ConfigError("algorithms=() is invalid: give at least one of " + ", ".join(ALGORITHMS))
        for a in self.algorithms:
            if a not in ALGORITHMS:
                raise ConfigError(f"algorithm={a!r} is invalid: must be one of {', '.join(ALGORITHMS)} or 'all'")
        for s in self.stages:
            if s not in PERMUTATIONS:
                raise ConfigError(f"stage={s!r} is invalid: must be one of {', '.join(PERMUTATIONS)}")
        if not self.stages:
            raise ConfigError("stages=() is invalid: give at least one permutation")
        for name in ("steps_per_stage", "eval_freq", "eval_episodes", "checkpoint_freq"):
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

    def preset(self, algorithm: str) -> dict[str, Any]:
        return self.presets.get(algorithm) or load_preset(algorithm)

    def to_json(self) -> str:
        return json.dumps(asdict(self), indent=2, sort_keys=True)

    @classmethod
    def from_json(cls, text: str) -> "RunConfig":
        raw = json.loads(text)
        raw["algorithms"], raw["stages"] = tuple(raw["algorithms"]), tuple(raw["stages"])
        return cls(**raw)


def resolve_presets(algorithms, changes_all: dict, changes_by_algo: dict[str, dict]) -> dict[str, dict]:
    out = {}
    for a in algorithms:
        preset = merge(load_preset(a), changes_all, "override") if changes_all else load_preset(a)
        if changes_by_algo.get(a):
            preset = merge(preset, changes_by_algo[a], f"{a} override")
        out[a] = preset
    return out


# -- state and files ---------------------------------------------------------------------------------
def _write_json(path: Path, data: dict) -> None:
    write_bytes_atomic(path, json.dumps(data, indent=2, sort_keys=True).encode())


def _save_model(model, path: Path, venv) -> None:
    with atomic_path(path, suffix=".zip") as tmp:
        model.save(tmp)
    if isinstance(venv, VecNormalize):
        with atomic_path(path.with_name(path.stem + "_vecnormalize.pkl")) as tmp:
            venv.save(tmp)


def _load_rows(path: Path) -> list[dict]:
    if not path.exists():
        return []
    with path.open() as f:
        return list(csv.DictReader(f))


def _write_rows(path: Path, rows: list[dict]) -> None:
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=EVAL_COLUMNS)
    writer.writeheader()
    writer.writerows(rows)
    write_bytes_atomic(path, buf.getvalue().encode())


class StageCallback(BaseCallback):
    """Periodic evaluation (CSV, TensorBoard, best model), atomic checkpoints and early advance."""

    def __init__(self, runner: "AlgorithmRun", stage: int, permutation: str, stage_start: int):
        super().__init__()
        self.runner, self.stage, self.permutation, self.stage_start = runner, stage, permutation, stage_start
        self._last_eval = self._last_ckpt = None

    def _on_training_start(self) -> None:
        self._last_eval = self._last_ckpt = self.model.num_timesteps

    def _on_step(self) -> bool:
        steps = self.model.num_timesteps
        if steps - self._last_ckpt >= self.runner.config.checkpoint_freq:
            self._last_ckpt = steps
            self.runner.checkpoint(self.model, self.training_env, self.stage)
        if steps - self._last_eval >= self.runner.config.eval_freq:
            self._last_eval = steps
            row = self.runner.evaluate(self.model, self.training_env, self.stage, self.permutation, self.stage_start)
            for key in ("success_rate", "collision_rate", "static_collision_rate", "dynamic_collision_rate",
                        "mean_path_length", "spl"):
                self.logger.record(f"eval/{key}", row[key])
            threshold = self.runner.config.advance_threshold
            if threshold is not None and row["success_rate"] >= threshold:
                return False
        return True


class AlgorithmRun:
    """Trains one algorithm through the stages of a RunConfig, inside ``folder``."""

    def __init__(self, config: RunConfig, algorithm: str, folder: Path, progress_bar: bool = True):
        self.config, self.algorithm, self.folder = config, algorithm, Path(folder)
        self.preset = config.preset(algorithm)
        self.progress_bar = progress_bar
        self.state_path = self.folder / "state.json"
        self.eval_path = self.folder / "eval.csv"
        self.rows = _load_rows(self.eval_path)
        self.state = json.loads(self.state_path.read_text()) if self.state_path.exists() else \
            {"done": [], "current": None, "stage_start": 0}
        self._best: dict[int, float] = {}
        self._t0 = time.time()

    def stage_dir(self, k: int) -> Path:
        return self.folder / f"stage{k + 1}_{self.config.stages[k]}"

    # -- evaluation and checkpoints ------------------------------------------------------------------
    def evaluate(self, model, venv, k: int, permutation: str, stage_start: int) -> dict:
        env = make_env(permutation, reward=self.preset["reward"], action_mode=self.preset["action_mode"])
        vecnorm = venv if isinstance(venv, VecNormalize) else None
        result = evaluate(model_policy(model, vecnorm), env, self.config.eval_episodes, EVAL_SEED_BASE)
        env.close()
        row = {"algorithm": self.algorithm, "stage": k + 1, "permutation": permutation,
               "timesteps": model.num_timesteps, "stage_timesteps": model.num_timesteps - stage_start,
               "wall_time": round(time.time() - self._t0, 1), **result.as_dict()}
        self.rows.append(row)
        _write_rows(self.eval_path, self.rows)
        if result.success_rate > self._best.get(k, -1.0):
            self._best[k] = result.success_rate
            _save_model(model, self.stage_dir(k) / "best_model.zip", venv)
        return row

    def checkpoint_path(self, k: int) -> Path:
        return self.folder / "checkpoints" / f"stage{k + 1}_last.zip"

    def checkpoint(self, model, venv, k: int) -> None:
        _save_model(model, self.checkpoint_path(k), venv)

    # -- stages --------------------------------------------------------------------------------------
    def _load(self, path: Path, venv):
        cls = ALGORITHM_CLASSES[self.algorithm]
        model = cls.load(path, env=venv, device="cpu")
        stats = path.with_name(path.stem + "_vecnormalize.pkl")
        if isinstance(venv, VecNormalize) and stats.exists():
            saved = VecNormalize.load(stats, venv.venv)
            venv.obs_rms, venv.ret_rms = saved.obs_rms, saved.ret_rms
        return model

    def run(self) -> list[dict]:
        cfg = self.config
        first = cfg.start_stage - 1
        for k in range(first, len(cfg.stages)):
            if k in self.state["done"]:
                continue
            self._run_stage(k, first)
        self.plot()
        return self.rows

    def _run_stage(self, k: int, first: int) -> None:
        cfg, perm = self.config, self.config.stages[k]
        venv = make_vec_env(perm, self.preset, cfg.seed + 7919 * k, cfg.n_envs, cfg.vec)
        ckpt = self.checkpoint_path(k)
        previous = [j for j in self.state["done"] if j < k]
        if self.state["current"] == k and ckpt.exists():
            model = self._load(ckpt, venv)  # resume inside this stage
            stage_start = self.state["stage_start"]
        elif previous:
            model = self._load(self.stage_dir(max(previous)) / "final_model.zip", venv)
            stage_start = model.num_timesteps
        else:
            model = build_model(self.preset, venv, cfg.seed)
            stage_start = 0
        if cfg.freeze_extractor and k > first:
            freeze_extractor(model)
        self.state.update(current=k, stage_start=stage_start)
        _write_json(self.state_path, self.state)
        model.set_logger(configure(str(self.folder / "logs" / self.stage_dir(k).name), ["csv", "tensorboard"]))
        remaining = cfg.steps_per_stage - (model.num_timesteps - stage_start)
        callback = StageCallback(self, k, perm, stage_start)
        reached = self._threshold_reached(k)
        if remaining > 0 and not reached:
            model.learn(total_timesteps=remaining, reset_num_timesteps=False, callback=callback,
                        progress_bar=self.progress_bar, log_interval=1 if self.algorithm == "ppo" else 10)
        last = self.rows[-1] if self.rows else None
        if last is None or int(last["stage"]) != k + 1 or int(last["timesteps"]) != model.num_timesteps:
            self.evaluate(model, venv, k, perm, stage_start)  # the stage's closing evaluation
        _save_model(model, self.stage_dir(k) / "final_model.zip", venv)
        if cfg.record_video:
            self._record(model, venv, k, perm)
        self.state["done"] = sorted(set(self.state["done"]) | {k})
        self.state["current"] = None
        _write_json(self.state_path, self.state)
        venv.close()
        self.plot()

    def _threshold_reached(self, k: int) -> bool:
        t = self.config.advance_threshold
        return t is not None and any(int(r["stage"]) == k + 1 and float(r["success_rate"]) >= t for r in self.rows)

    def _record(self, model, venv, k: int, perm: str) -> None:
        try:
            from ..recording import record_policy_video
        except ImportError:
            return
        vecnorm = venv if isinstance(venv, VecNormalize) else None
        record_policy_video(model_policy(model, vecnorm), perm, self.preset, self.stage_dir(k) / "rollout.mp4",
                            seed=EVAL_SEED_BASE)

    def plot(self) -> None:
        if self.rows:
            plot_curves(self.rows, self.folder / "plots", self.algorithm)


def run_curriculum(config: RunConfig, run_dir: str | Path, command: str = "", progress_bar: bool = True,
                   ) -> dict[str, list[dict]]:
    """Train each algorithm of ``config`` in ``run_dir``/<algo>; resumes whatever the folder already holds."""
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    if not (run_dir / "config.json").exists():
        write_bytes_atomic(run_dir / "config.json", config.to_json().encode())
        write_bytes_atomic(run_dir / "command.txt", (command + "\n").encode())
    results = {}
    for algorithm in config.algorithms:
        results[algorithm] = AlgorithmRun(config, algorithm, run_dir / algorithm, progress_bar).run()
    write_bytes_atomic(run_dir / "summary.json", json.dumps(summarise(results), indent=2).encode())
    return results


def summarise(results: dict[str, list[dict]]) -> dict:
    """Per algorithm and stage: the final and the best evaluation success, and the final row."""
    out: dict[str, dict] = {}
    for algorithm, rows in results.items():
        per_stage: dict[str, dict] = {}
        for row in rows:
            key = f"stage{row['stage']}_{row['permutation']}"
            entry = per_stage.setdefault(key, {"best_success_rate": 0.0})
            entry["best_success_rate"] = max(entry["best_success_rate"], float(row["success_rate"]))
            entry["final"] = {k: (float(v) if k not in ("algorithm", "permutation") else v) for k, v in row.items()}
        out[algorithm] = per_stage
    return out

