"""Evaluate saved models and baseline policies on Table III permutations; one table, JSON and CSV.

    python training/evaluate.py --model results/policies/dqn --baselines greedy,astar \\
        --permutations perm2,perm6 --episodes 100 --seed-start 5000000

Deterministic actions; episode seeds are seed-start + i, the same for every policy, so the rows compare
the same episodes. Success, static and dynamic collision rate, timeout rate, mean flown path length,
SPL (failures count 0) and mean steps per episode. Use seeds disjoint from training (small seeds) and
from the trainer's evaluation (10^6 + i): the default 5,000,000 is.
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

DEFAULT_SEED_START = 5_000_000
BASELINE_NAMES = ("astar", "local-astar", "greedy", "random")
PERMUTATION_NAMES = ("perm1", "perm2", "perm3", "perm4", "perm5", "perm6", "complex")
COLUMNS = (
    "policy",
    "permutation",
    "episodes",
    "success_rate",
    "static_collision_rate",
    "dynamic_collision_rate",
    "timeout_rate",
    "mean_path_length",
    "spl",
    "mean_steps",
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
    from uav_mujoco.actions import MODE_NAMES

    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument(
        "--model",
        action="append",
        default=[],
        metavar="PATH",
        help="a model .zip or a policy folder (repeatable); its VecNormalize statistics load with it",
    )
    p.add_argument("--algo", choices=("ppo", "dqn", "ddpg"), help="algorithm of --model (default: inferred)")
    p.add_argument(
        "--baselines", default="", metavar="LIST", help=f"comma-separated baselines: {', '.join(BASELINE_NAMES)}"
    )
    p.add_argument(
        "--permutations",
        default="perm2",
        metavar="LIST",
        help=f"comma-separated: {', '.join(PERMUTATION_NAMES)} or all",
    )
    p.add_argument("--episodes", type=int, default=100)
    p.add_argument("--seed-start", type=int, default=DEFAULT_SEED_START)
    p.add_argument(
        "--action-mode",
        choices=MODE_NAMES,
        default="discrete",
        help="action mode for the baselines (models use their own)",
    )
    p.add_argument("--out", type=Path, help="write OUT.json and OUT.csv (default: print only)")
    return p


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    p = parser()
    args = p.parse_args(argv)
    try:
        args.permutations = _list(args.permutations, PERMUTATION_NAMES, "--permutations")
        args.baselines = _list(args.baselines, BASELINE_NAMES, "--baselines") if args.baselines else []
    except argparse.ArgumentTypeError as error:
        p.error(str(error))
    if not args.model and not args.baselines:
        p.error("nothing to evaluate: give --model PATH and/or --baselines LIST")
    if args.episodes < 1:
        p.error(f"--episodes={args.episodes} is invalid: must be >= 1")
    if args.seed_start < 0:
        p.error(f"--seed-start={args.seed_start} is invalid: must be >= 0")
    if args.algo and len(args.model) > 1:
        p.error("--algo applies to one --model; give models whose algorithm can be inferred")
    for path in args.model:
        if not Path(path).exists():
            p.error(f"--model={path!r} is invalid: no such file or folder")
    return args


def policies(args):
    """(name, factory(permutation) -> (env, policy, on_start)) for every model and baseline asked for."""
    from uav_mujoco.agents.evaluation import model_policy
    from uav_mujoco.agents.loading import load_model
    from uav_mujoco.baselines import make_baseline
    from uav_mujoco.nav_env import make_env

    out = []
    for path in args.model:
        loaded = load_model(path, args.algo)  # once per model, not per permutation

        def factory(permutation, loaded=loaded):
            return loaded.make_env(permutation), model_policy(loaded.model, loaded.vec_normalize), None

        # a policy folder by its name, a zip by its folder and stem (runs hold many best_model.zip)
        name = Path(path).name if Path(path).is_dir() else f"{loaded.path.parent.name}/{loaded.path.stem}"
        out.append((name, factory))
    for name in args.baselines:

        def factory(permutation, name=name):
            env = make_env(permutation, action_mode=args.action_mode)
            policy = make_baseline(name, env, seed=args.seed_start)
            return env, policy, policy.reset

        out.append((name, factory))
    return out


def run(args) -> list[dict]:
    from uav_mujoco.agents.evaluation import evaluate

    rows = []
    for name, factory in policies(args):
        for permutation in args.permutations:
            env, policy, on_start = factory(permutation)
            result = evaluate(policy, env, args.episodes, args.seed_start, on_start)
            env.close()
            row = {"policy": name, "permutation": permutation, **result.as_dict()}
            rows.append(row)
            print(f"  {name:<16} {permutation:<8} success {row['success_rate']:.2f}  SPL {row['spl']:.2f}", flush=True)
    return rows


def table(rows: list[dict]) -> str:
    head = "| " + " | ".join(COLUMNS) + " |"
    lines = [head, "|" + " --- |" * len(COLUMNS)]
    for row in rows:
        cells = [f"{row[c]:.2f}" if isinstance(row[c], float) else str(row[c]) for c in COLUMNS]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def write(rows: list[dict], out: Path, args) -> None:
    from uav_mujoco.atomic import write_bytes_atomic

    meta = {"episodes": args.episodes, "seed_start": args.seed_start, "command": " ".join(sys.argv)}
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
    except ValueError as error:  # a model that cannot be read or does not fit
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
