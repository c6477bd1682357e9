"""Record evaluation videos of a trained SB3 model, or of the A*-following or random policy.

    python training/record.py --policy astar --permutation perm4 --episodes 3
    python training/record.py --model results/policies/dqn --permutation perm2
    python training/record.py --model runs/X/ppo/stage1_perm1/best_model.zip --permutation perm1
    python training/record.py --policy random --camera overview --gif

Writes OUT/<name>_ep<i>.mp4 (and .gif with --gif) and OUT/<name>_sheet.png, a contact sheet, where OUT is
--out-dir (default outputs/videos/, git-ignored).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np


def parser() -> argparse.ArgumentParser:
    from uav_mujoco.env_config import PERMUTATIONS
    from uav_mujoco.paths import VIDEOS
    from uav_mujoco.recording import CAMERAS
    p = argparse.ArgumentParser(prog="record.py", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--model", type=Path, help="an SB3 .zip saved by run_curriculum.py, or a policy folder")
    p.add_argument("--algo", choices=("ppo", "dqn", "ddpg"), help="the model's algorithm (default: inferred)")
    p.add_argument("--policy", choices=("astar", "local-astar", "greedy", "random"), default="astar",
                   help="baseline used when no --model is given")
    p.add_argument("--permutation", choices=sorted(PERMUTATIONS), default="perm4")
    p.add_argument("--episodes", type=int, default=2)
    p.add_argument("--seed", type=int, default=1_000_000)
    p.add_argument("--camera", choices=sorted(CAMERAS), default="chase")
    p.add_argument("--width", type=int, default=640)
    p.add_argument("--height", type=int, default=480)
    p.add_argument("--astar-overlay", action="store_true", help="draw the A* path")
    p.add_argument("--no-voxels", action="store_true", help="do not draw the local voxel map")
    p.add_argument("--wire-voxels", action="store_true", help="draw static voxels as outlines (faster)")
    p.add_argument("--gif", action="store_true", help="also write a gif")
    p.add_argument("--out-dir", type=Path, default=VIDEOS, help=f"output folder (default {VIDEOS}/)")
    p.add_argument("--name", default=None, help="file name stem (default: from the policy and permutation)")
    return p


def main(argv: list[str] | None = None) -> int:
    p = parser()
    args = p.parse_args(argv)
    if args.model is not None and not args.model.exists():
        p.error(f"--model {args.model} does not exist")
    if args.episodes < 1:
        p.error(f"--episodes={args.episodes} is invalid: must be >= 1")
    if not (16 <= args.width <= 4096 and 16 <= args.height <= 4096):
        p.error(f"--width/--height={args.width}x{args.height} is invalid: each must be in [16, 4096]")

    from tqdm import tqdm

    from uav_mujoco.agents.evaluation import outcome
    from uav_mujoco.baselines import make_baseline
    from uav_mujoco.gl import RenderingUnavailable
    from uav_mujoco.nav_env import make_env
    from uav_mujoco.recording import Overlays, RolloutRenderer, contact_sheet, play_episode, write_video

    on_start = None
    if args.model is not None:
        from uav_mujoco.agents.evaluation import model_policy
        from uav_mujoco.agents.loading import load_model
        try:
            loaded = load_model(args.model, args.algo)
        except ValueError as error:
            p.error(str(error))
        env = loaded.make_env(args.permutation)
        policy = model_policy(loaded.model, loaded.vec_normalize)
        name = args.name or f"{loaded.algorithm}_{args.permutation}"
    else:
        env = make_env(args.permutation)
        policy = make_baseline(args.policy, env, seed=args.seed)
        on_start = policy.reset
        name = args.name or f"{args.policy}_{args.permutation}"
    config = env.unwrapped.config

    overlays = Overlays(voxels=not args.no_voxels, astar=args.astar_overlay,
                        voxel_style="wire" if args.wire_voxels else "translucent")
    fps = 1.0 / config.period
    all_frames: list[np.ndarray] = []
    try:
        with RolloutRenderer(env, args.width, args.height, args.camera, overlays) as renderer:
            for i in tqdm(range(args.episodes), desc=f"recording {name}", unit="episode"):
                frames, info = play_episode(env, policy, renderer, args.seed + i, on_start)
                all_frames += frames
                path = write_video(frames, args.out_dir / f"{name}_ep{i}.mp4", fps)
                print(f"{path}  ({len(frames)} frames, {outcome(info)})")
                if args.gif:
                    print(write_video(frames, args.out_dir / f"{name}_ep{i}.gif", fps))
    except RenderingUnavailable as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    finally:
        env.close()
    print(contact_sheet(all_frames, args.out_dir / f"{name}_sheet.png"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
