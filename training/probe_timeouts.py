"""How a saved model's timeouts end: the voxels the UAV passed through in each timed-out episode's last steps.

    python training/probe_timeouts.py --model results/policies/ddpg_snap --permutation perm2 --episodes 100

A timeout that visits two voxels at the end is an oscillation, one voxel is a stall; more is wandering.
Episode seeds are seed-start + i, as in ``training/evaluate.py``, so the episodes are the same ones.
"""

from __future__ import annotations

import argparse
import sys
from collections import Counter
from pathlib import Path

from uav_mujoco.cli_help import HelpFormatter

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))


def main(argv: list[str] | None = None) -> int:
    from uav_mujoco.env.config import PERMUTATIONS

    parser = argparse.ArgumentParser(description=__doc__, formatter_class=HelpFormatter)
    parser.add_argument("--model", required=True, help="a model .zip or a policy folder")
    parser.add_argument("--permutation", default="perm2", choices=sorted(PERMUTATIONS), help="scene to fly")
    parser.add_argument("--episodes", type=int, default=100, help="episodes to fly")
    parser.add_argument("--seed-start", type=int, default=5_000_000, help="episode seeds are seed-start + i")
    parser.add_argument("--tail", type=int, default=20, help="last steps of a timeout to look at")
    args = parser.parse_args(argv)
    if args.episodes < 1:
        parser.error(f"--episodes={args.episodes} is invalid: must be >= 1")
    if args.tail < 2:
        parser.error(f"--tail={args.tail} is invalid: must be >= 2")
    if not Path(args.model).exists():
        parser.error(f"--model={args.model!r} is invalid: no such file or folder")

    from uav_mujoco.agents.evaluation import flight
    from uav_mujoco.env.policies import fly_episode, outcome

    try:  # the evaluation's own loader: the model's env, its VecNormalize statistics, deterministic actions
        env, policy, on_start, _ = flight(args.model, args.permutation)
    except ValueError as error:  # a model that cannot be read or does not fit
        print(f"error: {error}", file=sys.stderr)
        return 2
    uav = env.unwrapped
    counts: Counter[int] = Counter()
    outcomes: Counter[str] = Counter()
    for i in range(args.episodes):
        cells: list[tuple[int, ...]] = []

        def record(cells=cells) -> None:
            cells.append(tuple(int(v) for v in uav.scene.grid.index_of(uav.position)))

        info, _ = fly_episode(env, policy, args.seed_start + i, on_start, after_step=record)
        kind = outcome(info)
        outcomes[kind] += 1
        if kind == "timeout":
            counts[len(set(cells[-args.tail :]))] += 1
    env.close()
    print(f"{args.model} on {args.permutation}, {args.episodes} episodes from seed {args.seed_start}: {dict(outcomes)}")
    for distinct, n in sorted(counts.items()):
        print(f"  timeouts with {distinct} distinct voxel(s) in their last {args.tail} steps: {n}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
