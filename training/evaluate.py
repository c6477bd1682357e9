"""Evaluate trained policies and baselines on Table III permutations; one table, JSON and CSV.

    python training/evaluate.py --model dqn --baselines greedy,astar --permutations perm2,perm6 --episodes 100
    python training/evaluate.py --model ppo --model dqn --model ddpg --split test --episodes 300 --permutations all
    python training/evaluate.py --model dqn --baselines greedy --permutations perm6 --episodes 100 --failures
    python training/evaluate.py --model dqn --baselines local-astar --permutations perm3,perm6 --uavs 2,4,8

Deterministic actions; episode i is seed start + i, the same for every policy, so the rows compare the
same episodes. --split validation (the default, seeds 5,000,000 + i) is for every comparison used to
choose settings, checkpoints or policies; --split test (50,000,000 + i) only to report the committed
policies (uav_mujoco/agents/seeds.py); --seed-start N for anything else. Success with its 95 % Wilson
interval, static and dynamic collision rate, timeout rate, mean flown path length, SPL (failures count 0)
and mean steps per episode; with --failures, how many episodes failed in each class of
uav_mujoco/env/failures.py (static hits into mapped voxels, grazing or unmapped; mover hits by the mover
or the UAV approaching; timeouts stuck or looping). With --uavs N (or a list) every policy is flown by N
UAVs in one arena (uav_mujoco.multi; one shared model drives every UAV) and the figures are per UAV,
with the UAV-UAV collision rate beside the static and mover ones; --failures then counts UAV-episodes
per class (uav_mujoco/multi/failures.py: the same classes, and uav_uav for UAV-UAV hits).
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import sys
from pathlib import Path

from uav_mujoco.cli_help import HelpFormatter

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

BASELINE_NAMES = ("astar", "local-astar", "greedy", "random")
PERMUTATION_NAMES = ("perm1", "perm2", "perm3", "perm4", "perm5", "perm6", "complex")
COLUMNS = (
    "policy",
    "permutation",
    "episodes",
    "success_rate",
    "success_ci95_low",
    "success_ci95_high",
    "static_collision_rate",
    "dynamic_collision_rate",
    "timeout_rate",
    "mean_path_length",
    "spl",
    "mean_steps",
)

SWARM_COLUMNS = (
    "policy",
    "permutation",
    "n_uavs",
    "uav_episodes",
    "success_rate",
    "success_ci95_low",
    "success_ci95_high",
    "static_collision_rate",
    "dynamic_collision_rate",
    "uav_collision_rate",
    "timeout_rate",
    "spl",
)


def _list(value: str, allowed: tuple[str, ...], flag: str) -> list[str]:
    items = [v.strip() for v in value.split(",") if v.strip()]
    if "all" in items and flag == "--permutations":
        return list(allowed)
    bad = [v for v in items if v not in allowed]
    if bad or not items:
        raise argparse.ArgumentTypeError(
            f"{flag}={value!r} is invalid: valid values are {', '.join(allowed)}"
            + (" or all" if flag == "--permutations" else "")
        )
    return items


def parser() -> argparse.ArgumentParser:
    from uav_mujoco.agents.seeds import SPLIT_START
    from uav_mujoco.env.actions import MODE_NAMES

    p = argparse.ArgumentParser(prog="evaluate.py", description=__doc__, formatter_class=HelpFormatter)
    p.add_argument(
        "--model",
        action="append",
        default=[],
        metavar="POLICY",
        help="ppo, dqn or ddpg (the committed policies), a policy folder or a model .zip (repeatable); "
        "each flies the env it was trained for",
    )
    p.add_argument(
        "--baselines", default="", metavar="LIST", help=f"comma-separated baselines: {', '.join(BASELINE_NAMES)}"
    )
    p.add_argument(
        "--permutations",
        default="perm2",
        metavar="LIST",
        help=f"comma-separated: {', '.join(PERMUTATION_NAMES)} or all",
    )
    p.add_argument("--episodes", type=int, default=100, help="episodes per policy and permutation")
    p.add_argument(
        "--split",
        choices=tuple(SPLIT_START),
        default=None,
        help="episode seeds: "
        + ", ".join(f"{k} {v:,} + i" for k, v in SPLIT_START.items())
        + "; validation unless --seed-start is given",
    )
    p.add_argument("--seed-start", type=int, default=None, help="first episode seed instead of --split's")
    p.add_argument(
        "--action-mode",
        choices=MODE_NAMES,
        default="discrete",
        help="action mode for the baselines (models use their own)",
    )
    p.add_argument(
        "--failures",
        action="store_true",
        help="classify every failed episode (uav_mujoco/env/failures.py) and add a column per class: episodes "
        "of that class (with --uavs: UAV-episodes, and a uav_uav class)",
    )
    p.add_argument(
        "--shield",
        action="store_true",
        help="also fly every model with the safety shield (uav_mujoco/agents/shield.py): a second row per model "
        "and scene, named MODEL+shield",
    )
    p.add_argument(
        "--uavs",
        default="",
        metavar="LIST",
        help="comma-separated UAV counts (e.g. 2,4,8): fly every policy with that many UAVs in one arena and "
        "report per-UAV figures (baselines: greedy, local-astar); empty: the single-UAV env",
    )
    p.add_argument("--out", type=Path, help="write OUT.json and OUT.csv (None: print only)")
    return p


def _uav_counts(p: argparse.ArgumentParser, value: str) -> list[int]:
    from uav_mujoco.scene.config import MAX_UAVS

    try:
        counts = [int(v) for v in value.split(",") if v.strip()]
    except ValueError:
        counts = []
        p.error(f"--uavs={value!r} is invalid: give comma-separated integers from 1 to {MAX_UAVS}")
    bad = [n for n in counts if not 1 <= n <= MAX_UAVS]
    if bad:
        p.error(f"--uavs={value!r} is invalid: every count must be from 1 to {MAX_UAVS} (got {bad[0]})")
    return counts


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    p = parser()
    args = p.parse_args(argv)
    try:
        args.permutations = _list(args.permutations, PERMUTATION_NAMES, "--permutations")
        args.baselines = _list(args.baselines, BASELINE_NAMES, "--baselines") if args.baselines else []
    except argparse.ArgumentTypeError as error:
        p.error(str(error))
    args.uavs = _uav_counts(p, args.uavs)
    if args.uavs and args.shield:
        p.error("--uavs flies the multi-UAV env, which has no --shield yet: leave it out")
    if args.uavs and set(args.baselines) - {"greedy", "local-astar"}:
        p.error("--uavs takes the baselines greedy and local-astar (the others need the single-UAV env)")
    if not args.model and not args.baselines:
        p.error("nothing to evaluate: give --model PATH and/or --baselines LIST")
    if args.episodes < 1:
        p.error(f"--episodes={args.episodes} is invalid: must be >= 1")
    from uav_mujoco.agents.pretrained import source_error
    from uav_mujoco.agents.seeds import split_of, split_start

    if args.seed_start is not None and args.split is not None:
        p.error("--split and --seed-start both choose the episode seeds: give one of them")
    if args.seed_start is None:
        args.split = args.split or "validation"
        args.seed_start = split_start(args.split)
    elif args.seed_start < 0:
        p.error(f"--seed-start={args.seed_start} is invalid: must be >= 0")
    else:
        args.split = split_of(args.seed_start)
    for path in args.model:
        error = source_error("--model", path)
        if error:
            p.error(error)
    return args


def policies(args):
    """(name, factory(permutation) -> (env, policy, on_start)) for every model and baseline asked for."""
    from uav_mujoco.agents.pretrained import load_policy
    from uav_mujoco.env.baselines import make_baseline
    from uav_mujoco.env.nav_env import make_env

    out = []
    for source in args.model:
        trained = load_policy(source)  # once per policy, not per permutation
        MODEL_FILES[trained.name] = trained.loaded.path

        def factory(permutation, trained=trained):
            return trained.make_env(permutation), trained.predict, None

        # a policy folder by its name, a zip by its folder and stem (runs hold many best_model.zip)
        out.append((trained.name, factory))
        if args.shield:

            def shielded_factory(permutation, trained=trained):
                from uav_mujoco.agents.shield import shielded

                env = trained.make_env(permutation)
                return env, shielded(trained, env), None

            out.append((f"{trained.name}+shield", shielded_factory))
    for name in args.baselines:

        def factory(permutation, name=name):
            env = make_env(permutation, action_mode=args.action_mode)
            policy = make_baseline(name, env, seed=args.seed_start)
            return env, policy, policy.reset

        out.append((name, factory))
    return out


MODEL_FILES: dict[str, Path] = {}
"""The model file each row name read (baselines read none): the rows' ``model_sha256``."""


def result_row(name: str, permutation: str, split: str, figures: dict, trials: int, extra: dict | None = None) -> dict:
    """One output row: the policy, scene and split, its figures, the success rate's 95 % Wilson interval
    over ``trials`` (episodes, or UAV-episodes), then ``extra`` columns, then the provenance columns (the
    sha256 of the model file it read, the commit, the package versions)."""
    from uav_mujoco.agents.evaluation import wilson_interval
    from uav_mujoco.training.provenance import row_provenance

    low, high = wilson_interval(round(figures["success_rate"] * trials), trials)
    row = {"policy": name, "permutation": permutation, "split": split, **figures}
    row = {**row, "success_ci95_low": low, "success_ci95_high": high, **(extra or {})}
    return {**row, **row_provenance(MODEL_FILES.get(name.removesuffix("+shield")))}


def swarm_rows(args) -> list[dict]:
    """Per-UAV rows of every model (one shared model for all UAVs) and baseline, for each UAV count."""
    from uav_mujoco.agents.pretrained import load_policy
    from uav_mujoco.env.baselines import make_baseline
    from uav_mujoco.env.config import permutation_config
    from uav_mujoco.multi import MultiUavEnv
    from uav_mujoco.multi.evaluation import evaluate_swarm, per_uav, shared_policy
    from uav_mujoco.multi.failures import count_swarm_failures

    fliers = []
    for source in args.model:
        trained = load_policy(source)
        MODEL_FILES[trained.name] = trained.loaded.path
        fliers.append((trained.name, lambda perm, n, t=trained: (t.make_swarm(perm, n), shared_policy(t.predict))))
    for name in args.baselines:

        def baseline(perm, n, name=name):
            env = MultiUavEnv(permutation_config(perm, action_mode=args.action_mode), n_uavs=n)
            return env, per_uav(make_baseline(name, env, seed=args.seed_start))

        fliers.append((name, baseline))
    rows = []
    for name, make in fliers:
        for n in args.uavs:
            for permutation in args.permutations:
                env, act = make(permutation, n)
                classes: list[str | None] | None = [] if args.failures else None
                result = evaluate_swarm(act, env, args.episodes, args.seed_start, classes)
                env.close()
                failures = count_swarm_failures(classes) if classes is not None else {}
                row = result_row(name, permutation, args.split, result.as_dict(), result.uav_episodes, failures)
                rows.append(row)
                low, high = row["success_ci95_low"], row["success_ci95_high"]
                print(
                    f"  {name:<16} {permutation:<8} {n:>2} UAVs  success {row['success_rate']:.2f} "
                    f"[{low:.2f}, {high:.2f}]  UAV-UAV {row['uav_collision_rate']:.3f}  SPL {row['spl']:.2f}"
                    + "".join(f"  {k} {v}" for k, v in failures.items() if v),
                    flush=True,
                )
    return rows


def run(args) -> list[dict]:
    if args.uavs:
        return swarm_rows(args)
    from uav_mujoco.agents.evaluation import evaluate
    from uav_mujoco.env.failures import FailureRecorder, count_failures

    rows = []
    for name, factory in policies(args):
        for permutation in args.permutations:
            env, policy, on_start = factory(permutation)
            infos: list[dict] = []
            if args.failures:
                env = FailureRecorder(env)
            result = evaluate(policy, env, args.episodes, args.seed_start, on_start, infos)
            env.close()
            failures = count_failures(infos) if args.failures else {}
            row = result_row(name, permutation, args.split, result.as_dict(), result.episodes, failures)
            rows.append(row)
            low, high = row["success_ci95_low"], row["success_ci95_high"]
            print(
                f"  {name:<16} {permutation:<8} success {row['success_rate']:.2f} [{low:.2f}, {high:.2f}]  "
                f"SPL {row['spl']:.2f}" + "".join(f"  {k} {v}" for k, v in failures.items() if v),
                flush=True,
            )
    return rows


def table(rows: list[dict]) -> str:
    columns = SWARM_COLUMNS if "n_uavs" in rows[0] else COLUMNS
    head = "| " + " | ".join(columns) + " |"
    lines = [head, "|" + " --- |" * len(columns)]
    for row in rows:
        cells = [f"{row[c]:.2f}" if isinstance(row[c], float) else str(row[c]) for c in columns]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def write(rows: list[dict], out: Path, args) -> None:
    from uav_mujoco.atomic import write_bytes_atomic

    meta = {
        "episodes": args.episodes,
        "split": args.split,
        "seed_start": args.seed_start,
        "command": " ".join(["python", "training/evaluate.py", *sys.argv[1:]]),
    }
    write_bytes_atomic(out.with_suffix(".json"), json.dumps({"meta": meta, "rows": rows}, indent=2).encode())
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=list(rows[0]))
    writer.writeheader()
    writer.writerows(rows)
    write_bytes_atomic(out.with_suffix(".csv"), buf.getvalue().encode())


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    try:
        rows = run(args)
    except ValueError as error:  # a policy that cannot be read or does not fit (ConfigError included)
        print(f"error: {error}", file=sys.stderr)
        return 2
    print(table(rows))
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        write(rows, args.out, args)
        print(f"wrote {args.out.with_suffix('.json')} and {args.out.with_suffix('.csv')}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
