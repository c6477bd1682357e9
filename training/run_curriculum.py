"""Train PPO, DQN and/or DDPG through the paper's curriculum (Table III permutations in order).

    python training/run_curriculum.py                       # the embedded default (about 6 min here)
    python training/run_curriculum.py --algo all --stages perm1,perm2 --steps-per-stage 60000
    python training/run_curriculum.py --algo dqn --advance-threshold 0.9 --freeze-extractor
    python training/run_curriculum.py --algo ppo --start-stage 6      # straight to the last stage
    python training/run_curriculum.py --set hyperparameters.learning_rate=1e-4 --set ppo.n_envs=2
    python training/run_curriculum.py --resume runs/20261212-130000

Every run writes a folder (default runs/<time>) with the resolved config, the command line, checkpoints,
the best and final model of each stage, eval.csv and plots; --resume continues it after an interruption.
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import os
import shlex
import sys
import tomllib
from pathlib import Path

from uav_mujoco.agents.allocator import tune_malloc
from uav_mujoco.agents.threads import parse_threads

# The embedded default (the main job): PPO, DQN and DDPG each through permutations 1 and 2, up to 12k steps a
# stage (a stage ends early at 0.9 evaluation success), with the tuned presets (the --preset default) and
# the visited-voxel map channel, evaluated
# every 4k steps on 20 held-out episodes. It is an ordinary command line: running it with any flag
# instead starts from the flag defaults below, not from this list.
DEFAULT_ARGS = [
    "--algo",
    "all",
    "--stages",
    "perm1,perm2",
    "--steps-per-stage",
    "12000",
    "--advance-threshold",
    "0.9",
    "--eval-freq",
    "4000",
    "--eval-episodes",
    "20",
    "--set",
    'map_channels=["occupancy","visited"]',
]


def parser() -> argparse.ArgumentParser:
    from uav_mujoco.agents.presets import ALGORITHMS
    from uav_mujoco.env_config import PERMUTATIONS

    p = argparse.ArgumentParser(
        prog="run_curriculum.py", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("--algo", default="ppo", help=f"one of {', '.join(ALGORITHMS)}, a comma list, or 'all'")
    p.add_argument(
        "--stages",
        default=",".join(n for n in PERMUTATIONS if n.startswith("perm")),
        help=f"comma list of permutations in order ({', '.join(PERMUTATIONS)}); a stage may mix several, "
        "'perm2+perm6': every episode then draws one of them",
    )
    p.add_argument("--steps-per-stage", type=int, default=100_000)
    p.add_argument(
        "--advance-threshold",
        type=float,
        default=None,
        help="leave a stage once evaluation success reaches this rate (0-1)",
    )
    p.add_argument("--start-stage", type=int, default=1, help="1-based stage to start from, from scratch")
    p.add_argument(
        "--init-from",
        default=None,
        metavar="MODEL",
        help="start the first stage from this saved model (a .zip or a policy folder such as "
        "results/policies/ddpg) instead of new weights, e.g. a rehearsal stage 'perm2+perm3+perm6'",
    )
    p.add_argument("--freeze-extractor", action="store_true", help="freeze the Conv3d extractor after stage 1")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--n-envs", type=int, default=None, help="parallel envs (default: the preset's)")
    p.add_argument(
        "--vec",
        choices=("dummy", "subproc"),
        default="dummy",
        help="DummyVecEnv or SubprocVecEnv for the parallel envs",
    )
    p.add_argument("--eval-freq", type=int, default=5_000, help="env steps between evaluations")
    p.add_argument("--eval-episodes", type=int, default=20)
    p.add_argument(
        "--preset",
        choices=("paper", "tuned"),
        default="tuned",
        help="hyperparameter presets: 'paper' (Table II exactly) or 'tuned' (what learns here; "
        "each uav_mujoco/agents/presets/<algo>_tuned.toml lists its changes)",
    )
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a preset value, e.g. hyperparameters.gamma=0.99 or dqn.n_envs=2",
    )
    p.add_argument("--config", type=Path, help="TOML file of overrides ([ppo], [dqn], [ddpg] or top level)")
    p.add_argument("--run-dir", type=Path, default=None)
    p.add_argument("--resume", type=Path, default=None, help="continue the run in this folder")
    p.add_argument("--no-progress", action="store_true")
    p.add_argument("--no-video", action="store_true")
    p.add_argument(
        "--torch-threads",
        default="auto",
        help="torch CPU threads: a count, or 'auto' (default): 2 (the cores if fewer), 1 while other processes "
        "keep a core busy, re-checked every 30 s (uav_mujoco/agents/threads.py)",
    )
    return p


def build_config(args: argparse.Namespace, p: argparse.ArgumentParser):
    from uav_mujoco.agents.curriculum import RunConfig, resolve_presets
    from uav_mujoco.agents.presets import ALGORITHMS, deep_update, split_assignments
    from uav_mujoco.errors import ConfigError

    algorithms = ALGORITHMS if args.algo == "all" else tuple(a.strip() for a in args.algo.split(","))
    for a in algorithms:
        if a not in ALGORITHMS:
            p.error(f"--algo {a!r} is invalid: choose from {', '.join(ALGORITHMS)} or 'all'")
    changes_all: dict = {}
    changes_by_algo: dict[str, dict] = {a: {} for a in ALGORITHMS}
    try:
        if args.config is not None:
            if not args.config.exists():
                p.error(f"--config {args.config} does not exist")
            data = tomllib.loads(args.config.read_text())
            for key, value in data.items():
                (changes_by_algo[key].update(value) if key in ALGORITHMS else changes_all.update({key: value}))
        set_all, set_by_algo = split_assignments(args.set)
        deep_update(changes_all, set_all)
        for a in ALGORITHMS:
            deep_update(changes_by_algo[a], set_by_algo[a])
        presets = resolve_presets(algorithms, changes_all, changes_by_algo, args.preset)
        return RunConfig(
            algorithms=tuple(algorithms),
            stages=tuple(s.strip() for s in args.stages.split(",")),
            steps_per_stage=args.steps_per_stage,
            advance_threshold=args.advance_threshold,
            start_stage=args.start_stage,
            freeze_extractor=args.freeze_extractor,
            seed=args.seed,
            n_envs=args.n_envs,
            vec=args.vec,
            eval_freq=args.eval_freq,
            eval_episodes=args.eval_episodes,
            presets=presets,
            record_video=not args.no_video,
            init_from=args.init_from,
        )
    except (ConfigError, tomllib.TOMLDecodeError) as error:
        p.error(str(error))


RESUMABLE_FLAGS = ("--resume", "--no-progress", "--no-video", "--torch-threads")
"""Flags that may be given with --resume; every other flag must match the stored run or is refused."""
FIELD_OF_FLAG = {
    "--algo": "algorithms",
    "--stages": "stages",
    "--steps-per-stage": "steps_per_stage",
    "--advance-threshold": "advance_threshold",
    "--start-stage": "start_stage",
    "--init-from": "init_from",
    "--freeze-extractor": "freeze_extractor",
    "--seed": "seed",
    "--n-envs": "n_envs",
    "--vec": "vec",
    "--eval-freq": "eval_freq",
    "--eval-episodes": "eval_episodes",
    "--preset": "presets",
    "--set": "presets",
    "--config": "presets",
}


def given_flags(argv: list[str]) -> list[str]:
    return sorted({a.split("=", 1)[0] for a in argv if a.startswith("--")})


def resume_config(args: argparse.Namespace, argv: list[str], p: argparse.ArgumentParser):
    """The stored RunConfig of ``--resume``; flags that contradict it are refused, naming stored values."""
    from uav_mujoco.agents.curriculum import RunConfig
    from uav_mujoco.agents.run_state import RunFolderError

    run_dir = args.resume
    config_file = run_dir / "config.json"
    if not config_file.exists():
        p.error(f"--resume {run_dir} holds no config.json: not a run folder")
    try:
        stored = RunConfig.from_json(config_file.read_text(), config_file)
    except RunFolderError as error:
        p.error(str(error))
    others = [f for f in given_flags(argv) if f not in RESUMABLE_FLAGS]
    if others:
        wanted = build_config(args, p)
        conflicts = []
        for flag in others:
            field = FIELD_OF_FLAG.get(flag)
            if field is None:
                conflicts.append(f"{flag} (not allowed with --resume)")
            elif field != "presets" and getattr(wanted, field) != getattr(stored, field):
                conflicts.append(f"{flag} (stored: {getattr(stored, field)!r})")
            elif field == "presets" and any(wanted.preset(a) != stored.preset(a) for a in stored.algorithms):
                conflicts.append(f"{flag} (changes the stored presets; see {config_file})")
        if conflicts:
            p.error(
                f"--resume {run_dir} continues the run as stored; these flags contradict it: "
                f"{', '.join(conflicts)}. Flags allowed with --resume: {', '.join(RESUMABLE_FLAGS[1:])}"
            )
    return stored, run_dir


def run_is_complete(config, run_dir: Path) -> bool:
    for algorithm in config.algorithms:
        state = run_dir / algorithm / "state.json"
        if not state.exists():
            return False
        try:
            done = set(json.loads(state.read_text()).get("done", []))
        except json.JSONDecodeError:
            return False
        if not set(range(config.start_stage - 1, len(config.stages))) <= done:
            return False
    return True


def new_run_dir(requested: Path | None, p: argparse.ArgumentParser) -> Path:
    """Create the run folder exclusively: runs/<time>[-<n>] by default; a given --run-dir must be new or empty."""
    if requested is not None:
        try:
            requested.mkdir(parents=True, exist_ok=False)
        except FileExistsError:
            if any(requested.iterdir()):
                p.error(
                    f"--run-dir {requested} exists and is not empty: continue it with --resume {requested} "
                    f"or choose a new folder"
                )
        return requested
    base = Path("runs") / dt.datetime.now().strftime("%Y%m%d-%H%M%S")
    base.parent.mkdir(parents=True, exist_ok=True)
    for n in range(1000):
        candidate = base if n == 0 else base.with_name(f"{base.name}-{n}")
        try:
            candidate.mkdir()  # atomic: two trainers never get the same folder
            return candidate
        except FileExistsError:
            continue
    p.error(f"could not create a new run folder beside {base}")


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    p = parser()
    args = p.parse_args(argv if argv else DEFAULT_ARGS)  # before the heavy imports: --help stays fast
    try:
        threads = parse_threads(args.torch_threads)
    except ValueError as error:
        p.error(str(error))
    tune_malloc()
    import torch

    from uav_mujoco.agents import threads as torch_threads

    if threads is None:  # a team of 2 threads waits on a preempted one next to any busy process: 1 then
        governor = torch_threads.ThreadGovernor(min(2, os.cpu_count() or 1))
        torch_threads.install(governor)
        print(f"torch threads: auto, {governor.threads} (other processes' load {governor.others:.2f})", flush=True)
    else:
        torch.set_num_threads(threads)
    from uav_mujoco.agents.curriculum import run_curriculum
    from uav_mujoco.agents.run_state import RunFolderError
    from uav_mujoco.errors import ConfigError

    if args.resume is not None:
        config, run_dir = resume_config(args, argv, p)
        if run_is_complete(config, run_dir):
            print(
                f"run {run_dir} is complete: every stage of {', '.join(config.algorithms)} has finished; "
                f"nothing to do (its results are in {run_dir}/summary.json)",
                flush=True,
            )
            return 0
    else:
        config = build_config(args, p)
        run_dir = new_run_dir(args.run_dir, p)
    command = shlex.join(["python", "training/run_curriculum.py", *argv])
    print(f"run folder: {run_dir}", flush=True)
    try:
        results = run_curriculum(config, run_dir, command=command, progress_bar=not args.no_progress)
    except (RunFolderError, ConfigError) as error:
        p.error(str(error))
    from uav_mujoco.agents.reporting import results_table

    print(
        f"\nfinal evaluation of each stage ({config.eval_episodes} held-out episodes; "
        f"results in {run_dir}):\n{results_table(results)}",
        flush=True,
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
