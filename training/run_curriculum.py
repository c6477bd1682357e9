"""Train PPO, DQN and/or DDPG through the paper's curriculum (Table III permutations in order).

    python training/run_curriculum.py                       # the main job (its defaults below; about 30 min on 2 cores)
    python training/run_curriculum.py --seed 1              # the same job with another seed
    python training/run_curriculum.py --recipe training/recipes/dqn.toml   # re-make a committed policy
    python training/run_curriculum.py --algo dqn --stages perm1,perm2,perm3 --steps-per-stage 60000
    python training/run_curriculum.py --algo ppo --start-stage 6      # straight to the last stage
    python training/run_curriculum.py --set hyperparameters.learning_rate=1e-4 --set ppo.n_envs=2
    python training/run_curriculum.py --resume runs/20261212-130000

Every run writes a folder (default runs/<time>) with the resolved config, the command line, checkpoints,
the best and final model of each stage, eval.csv and plots; --resume continues it after an interruption.
With no argument it trains all three algorithms through permutations 1 and 2 (each stage ends early at
0.9 evaluation success) and closes with a table of its final models beside the committed policies and
the baselines on the same evaluation episodes. A --recipe run trains every phase of a recipe file into one
folder and exports RUN/policy/ with its policy.json.
"""

from __future__ import annotations

import argparse
import json
import shlex
import sys
import tomllib
from dataclasses import dataclass
from pathlib import Path

from uav_mujoco.agents.preset import ALGORITHMS, PRESET_FILES
from uav_mujoco.cli_help import HelpFormatter, add_flags, flag, flag_options, parsed
from uav_mujoco.env.config import PERMUTATIONS
from uav_mujoco.env.sensor import MAP_CHANNELS
from uav_mujoco.training.allocator import tune_malloc
from uav_mujoco.training.threads import parse_threads

PERMUTATION_NAMES = tuple(PERMUTATIONS)

MAIN_JOB_STEPS = "ppo=60000,dqn=12000,ddpg=12000"
"""The main job's stage budgets: PPO needs about 55k permutation-1 steps to reach 0.9 success, DQN and DDPG
reach their levels in 12k."""


def parse_steps(text: str) -> tuple[int, dict[str, int]]:
    """``--steps-per-stage``: 'N' for every algorithm, or 'ppo=N,dqn=M,...' (unnamed ones: the largest)."""

    def count(raw: str) -> int:
        try:
            value = int(raw.replace("_", ""))
        except ValueError:
            value = 0
        if value < 1:
            raise argparse.ArgumentTypeError(
                f"--steps-per-stage={text!r} is invalid: give an integer >= 1, or ALGO=N pairs such as {MAIN_JOB_STEPS}"
            )
        return value

    if "=" not in text:
        return count(text), {}
    per: dict[str, int] = {}
    for part in (p.strip() for p in text.split(",") if p.strip()):
        name, _, raw = part.partition("=")
        if name.strip() not in ALGORITHMS:
            raise argparse.ArgumentTypeError(
                f"--steps-per-stage={text!r} is invalid: {name.strip()!r} is not one of {', '.join(ALGORITHMS)}"
            )
        per[name.strip()] = count(raw)
    return max(per.values()), per


@dataclass(frozen=True)
class CurriculumFlags:
    """The script's flags, each declared once: its default is the main job's. ``run_field``: the RunConfig
    field it sets ("presets": it changes the agent presets), checked against a stored run by --resume;
    ``resumable``: allowed with --resume; ``recipe``: allowed with --recipe."""

    algo: str = flag("all", f"one of {', '.join(ALGORITHMS)}, a comma list, or 'all'", run_field="algorithms")
    stages: str = flag(
        "perm1,perm2",
        f"comma list of permutations in order ({', '.join(PERMUTATION_NAMES)}); a stage may mix several, "
        "'perm2+perm6': every episode then draws one of them",
        run_field="stages",
    )
    steps_per_stage: str = flag(
        MAIN_JOB_STEPS,
        "env steps per stage: one integer for every algorithm, or ALGO=N pairs",
        run_field="steps_per_stage",
    )
    advance_threshold: float = flag(
        0.9,
        "leave a stage once evaluation success reaches this rate (0-1); 0 or less: spend every budget",
        run_field="advance_threshold",
    )
    start_stage: int = flag(1, "1-based stage to start from, from new weights", run_field="start_stage")
    init_from: str | None = flag(
        None,
        "start the first stage from this saved model (a .zip or a policy folder such as results/policies/dqn) "
        "instead of new weights; train with its env settings (its policy.json)",
        metavar="MODEL",
        run_field="init_from",
    )
    freeze_extractor: bool = flag(False, "freeze the Conv3d extractor after stage 1", run_field="freeze_extractor")
    seed: int = flag(0, "the run's seed (training range: 0 to 99,999)", run_field="seed")
    n_envs: int | None = flag(None, "parallel envs (default: the preset's)", run_field="n_envs")
    uavs: int = flag(
        1,
        "UAVs per training arena: above 1 one shared model flies them all, each UAV a slot of the vector env, "
        "and evaluations are per UAV (uav_mujoco.multi)",
        run_field="uavs",
    )
    vec: str = flag("dummy", "DummyVecEnv or SubprocVecEnv for the envs", choices=("dummy", "subproc"), run_field="vec")
    eval_freq: int = flag(4_000, "env steps between evaluations", run_field="eval_freq")
    eval_episodes: int = flag(20, "episodes per evaluation (validation seeds 1,000,000 + i)", run_field="eval_episodes")
    preset: str = flag(
        "tuned",
        "preset files: 'paper' (Table II exactly) or 'tuned' (each uav_mujoco/agents/presets/<algo>_tuned.toml "
        "lists its changes)",
        choices=PRESET_FILES,
        run_field="presets",
    )
    map_channels: str = flag(
        "occupancy,visited",
        f"comma list of map channels for every algorithm ({', '.join(MAP_CHANNELS)}); 'occupancy' alone is the "
        "paper's map",
        run_field="presets",
    )
    set: tuple[str, ...] = flag(
        (),
        "override a preset value, e.g. hyperparameters.gamma=0.99 or dqn.n_envs=2 (repeatable)",
        metavar="KEY=VALUE",
        run_field="presets",
    )
    config: Path | None = flag(None, "TOML file of overrides ([ppo], [dqn], [ddpg] or top level)", run_field="presets")
    recipe: Path | None = flag(
        None,
        "train every phase of a recipe file (training/recipes/*.toml) into one run folder; the recipe sets "
        "everything the flags above would",
        recipe=True,
    )
    cap_steps: int | None = flag(
        None,
        "with --recipe: every stage at most N steps, evaluations every N (a smoke test of the recipe)",
        metavar="N",
        recipe=True,
    )
    run_dir: Path | None = flag(None, "the run folder (default: runs/<time>)", recipe=True)
    resume: Path | None = flag(None, "continue the run (or recipe run) in this folder", recipe=True, resumable=True)
    no_progress: bool = flag(False, "no progress bars (lines only)", recipe=True, resumable=True)
    no_video: bool = flag(False, "no rollout video at the end of each stage", recipe=True, resumable=True)
    no_compare: bool = flag(
        False, "skip the closing table of the final models beside the committed policies and baselines", resumable=True
    )
    torch_threads: str = flag(
        "1",
        "torch CPU threads for the whole run, recorded in config.json: a count, or 'auto' (2, or 1 while other "
        "processes keep a core busy, re-checked every 30 s): faster on a busy machine, but the thread count then "
        "changes the floating-point results and a seed no longer fixes the run",
        run_field="torch_threads",
    )


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="run_curriculum.py", description=__doc__, formatter_class=HelpFormatter)
    add_flags(p, CurriculumFlags)
    return p


def build_config(args: argparse.Namespace, p: argparse.ArgumentParser):
    from uav_mujoco.agents.overrides import deep_update, split_assignments
    from uav_mujoco.errors import ConfigError
    from uav_mujoco.training.run_config import RunConfig, resolve_presets

    flags = parsed(CurriculumFlags, args)
    algorithms = ALGORITHMS if flags.algo == "all" else tuple(a.strip() for a in flags.algo.split(","))
    for a in algorithms:
        if a not in ALGORITHMS:
            p.error(f"--algo {a!r} is invalid: choose from {', '.join(ALGORITHMS)} or 'all'")
    changes_all: dict = {}
    changes_by_algo: dict[str, dict] = {a: {} for a in ALGORITHMS}
    try:
        if flags.config is not None:
            if not flags.config.exists():
                p.error(f"--config {flags.config} does not exist")
            data = tomllib.loads(flags.config.read_text())
            for key, value in data.items():
                (changes_by_algo[key].update(value) if key in ALGORITHMS else changes_all.update({key: value}))
        set_all, set_by_algo = split_assignments(list(flags.set))
        deep_update(changes_all, set_all)
        for a in ALGORITHMS:
            deep_update(changes_by_algo[a], set_by_algo[a])
        channels = [c.strip() for c in flags.map_channels.split(",") if c.strip()]
        changes_all = {"map_channels": channels, **changes_all}
        presets = resolve_presets(algorithms, changes_all, changes_by_algo, flags.preset)
        try:
            steps, per_algorithm = parse_steps(flags.steps_per_stage)
            count = parse_threads(flags.torch_threads)
        except (argparse.ArgumentTypeError, ValueError) as error:
            p.error(str(error))
        config = RunConfig(
            algorithms=tuple(algorithms),
            stages=tuple(s.strip() for s in flags.stages.split(",")),
            steps_per_stage=steps,
            algorithm_steps={a: n for a, n in per_algorithm.items() if a in algorithms},
            advance_threshold=flags.advance_threshold if flags.advance_threshold > 0 else None,
            start_stage=flags.start_stage,
            freeze_extractor=flags.freeze_extractor,
            seed=flags.seed,
            n_envs=flags.n_envs,
            uavs=flags.uavs,
            vec=flags.vec,
            eval_freq=flags.eval_freq,
            eval_episodes=flags.eval_episodes,
            presets=presets,
            record_video=not flags.no_video,
            init_from=flags.init_from,
            torch_threads="auto" if count is None else count,
        )
        config.check_init_from()  # reads the model file: here, where --init-from enters
        return config
    except (ConfigError, tomllib.TOMLDecodeError) as error:
        p.error(str(error))


FLAGS = flag_options(CurriculumFlags)
RESUMABLE_FLAGS = tuple(name for name, options in FLAGS.items() if options.get("resumable"))
"""Flags that may be given with --resume; every other flag must match the stored run or is refused."""
RECIPE_FLAGS = tuple(name for name, options in FLAGS.items() if options.get("recipe"))
"""Flags that may go with --recipe; the recipe sets everything else."""


def given_flags(argv: list[str]) -> list[str]:
    return sorted({a.split("=", 1)[0] for a in argv if a.startswith("--")})


def resume_config(args: argparse.Namespace, argv: list[str], p: argparse.ArgumentParser):
    """The stored RunConfig of ``--resume``; flags that contradict it are refused, naming stored values."""
    from uav_mujoco.training.run_config import RunConfig
    from uav_mujoco.training.run_state import RunFolderError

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
        for flag_given in others:
            field = FLAGS.get(flag_given, {}).get("run_field")
            if field is None:
                conflicts.append(f"{flag_given} (not allowed with --resume)")
            elif field != "presets" and getattr(wanted, field) != getattr(stored, field):
                conflicts.append(f"{flag_given} (stored: {getattr(stored, field)!r})")
            elif field == "presets" and any(wanted.preset(a) != stored.preset(a) for a in stored.algorithms):
                conflicts.append(f"{flag_given} (changes the stored presets; see {config_file})")
        if conflicts:
            p.error(
                f"--resume {run_dir} continues the run as stored; these flags contradict it: "
                f"{', '.join(conflicts)}. Flags allowed with --resume: {', '.join(RESUMABLE_FLAGS[1:])}"
            )
    return stored, run_dir


def set_threads(value: int | str) -> None:
    from uav_mujoco.training.threads import use_threads

    print(use_threads(value), flush=True)


def new_run_dir(requested: Path | None, p: argparse.ArgumentParser) -> Path:
    from uav_mujoco.training.run_folder import new_run_dir as make
    from uav_mujoco.training.run_state import RunFolderError

    try:
        return make(requested)
    except RunFolderError as error:
        p.error(str(error))


ROOT = Path(__file__).resolve().parent.parent


def recipe_source(path: Path) -> str:
    """How a policy.json names its recipe: the path inside this repository, else the file's name (never a
    machine's absolute path)."""
    try:
        return path.resolve().relative_to(ROOT).as_posix()
    except ValueError:
        return path.name


def recipe_main(args: argparse.Namespace, argv: list[str], p: argparse.ArgumentParser) -> int:
    """--recipe FILE (a new run) or --resume RUN of a recipe run."""
    from uav_mujoco.errors import ConfigError
    from uav_mujoco.training.recipe import load_recipe, parse_recipe
    from uav_mujoco.training.recipe_run import run_recipe
    from uav_mujoco.training.run_folder import RECIPE_FILE
    from uav_mujoco.training.run_state import RunFolderError

    others = [f for f in given_flags(argv) if f not in RECIPE_FLAGS]
    if others:
        p.error(
            f"{', '.join(others)} cannot go with a recipe run: the recipe sets them; allowed: {', '.join(RECIPE_FLAGS)}"
        )
    try:
        if args.resume is not None:
            if args.recipe is not None or args.cap_steps is not None:
                p.error("--resume RUN continues a recipe run as stored: give it without --recipe and --cap-steps")
            run_dir = args.resume
            record = json.loads((run_dir / "recipe.json").read_text())
            text, source = (run_dir / RECIPE_FILE).read_text(), record["path"]
            recipe = parse_recipe(text, record["name"])
            if record.get("cap_steps") is not None:
                recipe = recipe.capped(int(record["cap_steps"]))
        else:
            recipe, text = load_recipe(args.recipe), args.recipe.read_text()
            source = recipe_source(args.recipe)
            if args.cap_steps is not None:
                recipe = recipe.capped(args.cap_steps)
            run_dir = new_run_dir(args.run_dir, p)
    except ConfigError as error:
        p.error(str(error))
    set_threads(recipe.torch_threads)
    print(f"recipe {recipe.name} ({len(recipe.phases)} phases) in run folder: {run_dir}", flush=True)
    try:
        folder = run_recipe(recipe, text, run_dir, source, progress_bar=not args.no_progress)
    except (RunFolderError, ConfigError) as error:
        p.error(str(error))
    meta = json.loads((folder / "policy.json").read_text())
    print(
        f"\nrecipe {recipe.name}: {meta['timesteps']:,} env steps in {meta['wall_time_s'] / 60:.1f} min; "
        f"policy folder {folder}",
        flush=True,
    )
    return 0


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    p = parser()
    args = p.parse_args(argv)  # before the heavy imports: --help stays fast
    tune_malloc()  # before torch is imported
    from uav_mujoco.training.run_folder import is_recipe_run, run_is_complete

    if args.recipe is not None or (args.resume is not None and is_recipe_run(args.resume)):
        return recipe_main(args, argv, p)
    if args.cap_steps is not None:
        p.error("--cap-steps goes with --recipe only")
    from uav_mujoco.errors import ConfigError
    from uav_mujoco.training.run_state import RunFolderError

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
    set_threads(config.torch_threads)
    from uav_mujoco.training.curriculum import run_curriculum

    command = shlex.join(["python", "training/run_curriculum.py", *argv])
    print(f"run folder: {run_dir}", flush=True)
    try:
        results = run_curriculum(config, run_dir, command=command, progress_bar=not args.no_progress)
    except (RunFolderError, ConfigError) as error:
        p.error(str(error))
    from uav_mujoco.training.reporting import results_table

    print(
        f"\nfinal evaluation of each stage ({config.eval_episodes} held-out episodes; "
        f"results in {run_dir}):\n{results_table(results)}",
        flush=True,
    )
    if not args.no_compare:
        from uav_mujoco.training.comparison import comparison_table

        print(comparison_table(config, run_dir, results), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
