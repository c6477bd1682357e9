"""How far a velocity-command policy flies from the shield's command, and how far it had before each static hit.

    python training/probe_grazing.py --model ddpg --permutation perm6 --episodes 150 --seed-start 5001000

Each step, the shield's command for the actor's (``--shield`` of ``training/evaluate.py``: the command nearest
to it whose predicted flight keeps the UAV's sphere clear of the voxels its map shows occupied) is computed
beside the actor's, which is flown. Printed: the share of steps whose two commands differ by more than
``--bend`` (the steps the shield would bend), and for each static hit its failure class (``--failures``'s
classes) with the gap |u - shield(u)| at the hit's step and the step before. A policy that learned the
shield's corrections bends few steps; one that still grazes after that hits where small gaps matter.
Episode seeds are seed-start + i, as in ``training/evaluate.py``.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from uav_mujoco.cli_help import HelpFormatter

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    from uav_mujoco.env.config import PERMUTATIONS

    parser = argparse.ArgumentParser(description=__doc__, formatter_class=HelpFormatter)
    parser.add_argument("--model", required=True, help="a committed policy name, a policy folder or a zip")
    parser.add_argument("--permutation", default="perm6", choices=sorted(PERMUTATIONS), help="scene to fly")
    parser.add_argument("--episodes", type=int, default=100, help="episodes to fly")
    parser.add_argument("--seed-start", type=int, default=5_001_000, help="episode seeds are seed-start + i")
    parser.add_argument("--bend", type=float, default=0.05, help="a gap above this counts as a bent step")
    parser.add_argument("--out", type=Path, help="also write the figures and each hit's steps to this JSON")
    args = parser.parse_args(argv)
    if args.episodes < 1:
        parser.error(f"--episodes={args.episodes} is invalid: must be >= 1")
    if not (np.isfinite(args.bend) and args.bend > 0):
        parser.error(f"--bend={args.bend} is invalid: must be a number > 0")
    from uav_mujoco.agents.pretrained import source_error

    problem = source_error("--model", args.model)
    if problem:
        parser.error(problem)
    return args


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    from uav_mujoco.agents.pretrained import load_policy
    from uav_mujoco.agents.shield import shielded_velocity
    from uav_mujoco.env.actions import CONTINUOUS
    from uav_mujoco.env.failures import FailureRecorder

    try:
        policy = load_policy(args.model)
    except ValueError as error:  # a model that cannot be read
        print(f"error: {error}", file=sys.stderr)
        return 2
    env = FailureRecorder(policy.make_env(args.permutation))
    mode = env.unwrapped.config.action_mode
    if mode != CONTINUOUS:
        print(f"error: --model={args.model!r} flies {mode!r} actions: give a velocity-command policy", file=sys.stderr)
        return 2
    nav = env.unwrapped
    gaps, hits = [], []
    for i in range(args.episodes):
        obs, _ = env.reset(seed=args.seed_start + i)
        episode: list[float] = []
        done, info = False, {}
        while not done:
            action = np.asarray(policy.predict(obs), dtype=np.float32)
            episode.append(float(np.linalg.norm(np.clip(action, -1, 1) - shielded_velocity(nav, action))))
            obs, _, terminated, truncated, info = env.step(action)
            done = terminated or truncated
        gaps += episode
        if info.get("collision") == "static":
            before = episode[-2] if len(episode) > 1 else float("nan")
            hits.append(
                {"seed": args.seed_start + i, "failure": info["failure"], "gap": episode[-1], "gap_before": before}
            )
    env.close()
    bent = float(np.mean(np.asarray(gaps) > args.bend))
    figures = {
        "model": args.model,
        "permutation": args.permutation,
        "episodes": args.episodes,
        "seed_start": args.seed_start,
        "steps": len(gaps),
        "bent_share": bent,
        "static_hits": len(hits),
        "median_gap_at_hit": float(np.median([h["gap"] for h in hits])) if hits else None,
        "median_gap_before_hit": float(np.median([h["gap_before"] for h in hits])) if hits else None,
        "hits_bent_at_or_before": sum(max(h["gap"], h["gap_before"]) > args.bend for h in hits),
    }
    print(
        f"{args.model} on {args.permutation}, {args.episodes} episodes from seed {args.seed_start}: {len(gaps)} steps"
    )
    print(f"  steps the shield would bend (|u - shield(u)| > {args.bend:g}): {bent:.3f}")
    print(f"  static hits: {len(hits)} ({', '.join(sorted({h['failure'] for h in hits})) or 'none'})")
    for h in hits:
        print(f"    seed {h['seed']}: {h['failure']}, gap {h['gap']:.2f} at the hit, {h['gap_before']:.2f} before it")
    if hits:
        print(
            f"  median gap at the hit {figures['median_gap_at_hit']:.2f}, before {figures['median_gap_before_hit']:.2f}"
        )
    if args.out:
        from uav_mujoco.atomic import write_bytes_atomic

        write_bytes_atomic(args.out, (json.dumps({**figures, "hits": hits}, indent=1) + "\n").encode())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
