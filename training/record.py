"""Record evaluation videos of a trained SB3 model or a baseline policy, smooth and captioned.

    python training/record.py --policy astar --permutation perm4 --episodes 3
    python training/record.py --model dqn --permutation perm6 --gif           # a committed policy
    python training/record.py --model results/policies/ppo --permutation perm6 --episodes 4 --grid
    python training/record.py --model results/policies/dqn --compare astar --permutation perm4
    python training/record.py --policy random --camera overview --fps 0        # one frame per step
    python training/record.py --model dqn --permutation perm6 --uavs 4 --gif  # 4 UAVs, one shared policy

Writes into OUT (--out-dir, default outputs/videos/, git-ignored): OUT/<name>_ep<i>.mp4 per episode
(and OUT/<name>_ep<i>.gif with --gif) and OUT/<name>_sheet.png, a contact sheet; with --grid, the
episodes as one grid video OUT/<name>_grid.mp4 instead; with --compare, the two policies side by side on
the same seeds, OUT/<name>_vs_<other>_ep<i>.mp4. Frames come from the physics states inside each step
at --fps frames per simulated second (default 25), so the video plays in real time. With --uavs N, N
UAVs fly one arena (the model shared by all, or the baseline greedy / local-astar for each) seen from the
overview camera, each with its own trail and goal in its colour: OUT/<name>_uavs<N>_ep<i>.mp4.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from uav_mujoco.cli_help import HelpFormatter


def parser() -> argparse.ArgumentParser:
    from uav_mujoco.env.baselines import BASELINES
    from uav_mujoco.env.config import PERMUTATIONS
    from uav_mujoco.paths import VIDEOS
    from uav_mujoco.render.recording import CAMERAS

    p = argparse.ArgumentParser(prog="record.py", description=__doc__, formatter_class=HelpFormatter)
    p.add_argument(
        "--model", help="a trained policy: ppo, dqn or ddpg (the committed ones), a policy folder, or a model .zip"
    )
    p.add_argument("--policy", choices=BASELINES, default="astar", help="baseline used when no --model is given")
    p.add_argument(
        "--compare",
        metavar="POLICY",
        help="a second policy (a baseline name or a model path) side by side on the same seeds",
    )
    p.add_argument("--permutation", choices=sorted(PERMUTATIONS), default="perm4", help="scene to fly")
    p.add_argument("--episodes", type=int, default=2, help="episodes to record")
    p.add_argument("--seed", type=int, default=1_000_000, help="episode seeds are seed + i")
    p.add_argument("--camera", choices=sorted(CAMERAS), default="chase", help="camera to render from")
    p.add_argument("--width", type=int, default=640, help="frame width in pixels")
    p.add_argument("--height", type=int, default=480, help="frame height in pixels")
    p.add_argument(
        "--fps", type=float, default=25.0, help="frames per simulated second (real time); 0: one frame per env step"
    )
    p.add_argument("--no-caption", action="store_true", help="no text band (policy, step, distance, outcome)")
    p.add_argument("--grid", action="store_true", help="write the episodes as one grid video")
    p.add_argument("--astar-overlay", action="store_true", help="draw the A* path")
    p.add_argument("--no-voxels", action="store_true", help="do not draw the local voxel map")
    p.add_argument("--wire-voxels", action="store_true", help="draw static voxels as outlines (faster)")
    p.add_argument("--gif", action="store_true", help="also write a gif of each video")
    p.add_argument(
        "--uavs",
        type=int,
        default=1,
        help="UAVs in one arena (above 1: the multi-UAV env, the overview camera, a trail and goal per UAV)",
    )
    p.add_argument("--out-dir", type=Path, default=VIDEOS, help=f"output folder (default: {VIDEOS}/)")
    p.add_argument("--name", default=None, help="file name stem (default: from the policy and permutation)")
    return p


def _policy(p: argparse.ArgumentParser, source: str | Path, permutation: str, seed: int):
    """(env, policy, on_start, name) of a trained policy or a baseline name; a bad one is a CLI error."""
    from uav_mujoco.agents.evaluation import flight

    try:
        return flight(source, permutation, seed)
    except ValueError as error:
        p.error(str(error))


def main(argv: list[str] | None = None) -> int:
    from uav_mujoco.env.baselines import BASELINES

    p = parser()
    args = p.parse_args(argv)
    from uav_mujoco.agents.pretrained import COMMITTED, EXTRA, source_error

    error = source_error("--model", args.model) if args.model is not None else None
    if error:
        p.error(error)
    known = (*BASELINES, *COMMITTED, *EXTRA)
    if args.compare is not None and args.compare not in known and not Path(args.compare).exists():
        p.error(
            f"--compare={args.compare!r} is invalid: give a baseline ({', '.join(BASELINES)}), a committed policy "
            f"({', '.join((*COMMITTED, *EXTRA))}) or an existing model path"
        )
    if args.episodes < 1:
        p.error(f"--episodes={args.episodes} is invalid: must be >= 1")
    if not (16 <= args.width <= 4096 and 16 <= args.height <= 4096):
        p.error(f"--width/--height={args.width}x{args.height} is invalid: each must be in [16, 4096]")
    if not args.fps >= 0 or args.fps > 1000:
        p.error(f"--fps={args.fps} is invalid: must be in [0, 1000] (0: one frame per env step)")

    if args.uavs != 1:
        return record_swarm(p, args)

    from uav_mujoco.env.policies import outcome
    from uav_mujoco.gl import RenderingUnavailable
    from uav_mujoco.render.recording import Overlays, RolloutRenderer
    from uav_mujoco.render.video_layout import tile
    from uav_mujoco.render.videos import contact_sheet, play_episode, video_fps, write_video

    fps = args.fps or None
    overlays = Overlays(
        voxels=not args.no_voxels, astar=args.astar_overlay, voxel_style="wire" if args.wire_voxels else "translucent"
    )
    sources = [args.model if args.model is not None else args.policy]
    if args.compare is not None:
        sources.append(args.compare)
    flights = [_policy(p, source, args.permutation, args.seed) for source in sources]
    names = [name for *_, name in flights]
    name = args.name or "_vs_".join(f"{n}" for n in names) + f"_{args.permutation}"
    videos: list[list[list]] = [[] for _ in flights]  # per policy, per episode: frames
    try:
        for j, (env, policy, on_start, policy_name) in enumerate(flights):
            with RolloutRenderer(env, args.width, args.height, args.camera, overlays) as renderer:
                for i in range(args.episodes):
                    label = None if args.no_caption else f"{policy_name} | {args.permutation} | episode {i}"
                    frames, info = play_episode(
                        env, policy, renderer, args.seed + i, on_start, fps=fps, label=label, hold=0.5
                    )
                    videos[j].append(frames)
                    print(
                        f"{policy_name} episode {i} (seed {args.seed + i}): {outcome(info)}, "
                        f"{info['steps']} steps, {len(frames)} frames",
                        flush=True,
                    )
    except RenderingUnavailable as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    finally:
        for env, *_ in flights:
            env.close()
    rate = video_fps(flights[0][0].unwrapped.config, fps)
    if len(videos) == 2:  # side by side, episode by episode
        outputs = [(f"{name}_ep{i}", tile([videos[0][i], videos[1][i]], columns=2)) for i in range(args.episodes)]
    elif args.grid:
        outputs = [(f"{name}_grid", tile(videos[0]))]
    else:
        outputs = [(f"{name}_ep{i}", frames) for i, frames in enumerate(videos[0])]
    for stem, frames in outputs:
        print(write_video(frames, args.out_dir / f"{stem}.mp4", rate), flush=True)
        if args.gif:
            print(write_video(frames, args.out_dir / f"{stem}.gif", rate), flush=True)
    print(contact_sheet([f for stem, frames in outputs for f in frames], args.out_dir / f"{name}_sheet.png"))
    return 0


def record_swarm(p: argparse.ArgumentParser, args: argparse.Namespace) -> int:
    """--uavs N: every episode of N UAVs in one arena as a video, a contact sheet of them all."""
    from uav_mujoco.scene.config import MAX_UAVS

    if not 2 <= args.uavs <= MAX_UAVS:
        p.error(f"--uavs={args.uavs} is invalid: must be from 1 to {MAX_UAVS}")
    if args.compare is not None or args.grid:
        p.error("--uavs records one policy's episodes: leave out --compare and --grid")
    if args.model is None and args.policy not in ("greedy", "local-astar"):
        p.error(f"--policy={args.policy!r} is invalid with --uavs: give --model, or --policy greedy or local-astar")
    from uav_mujoco.errors import ConfigError
    from uav_mujoco.gl import RenderingUnavailable
    from uav_mujoco.render.swarm_video import SwarmRenderer, outcome_counts, play_swarm
    from uav_mujoco.render.videos import contact_sheet, video_fps, write_video

    try:
        env, act, policy_name = _swarm(args)
    except (ConfigError, ValueError) as error:
        p.error(str(error))
    fps = args.fps or None
    name = args.name or f"{policy_name}_{args.permutation}_uavs{args.uavs}"
    written: list = []
    try:
        with SwarmRenderer(env, args.width, args.height) as renderer:
            for i in range(args.episodes):
                label = None if args.no_caption else f"{policy_name} x{args.uavs} | {args.permutation}"
                frames, outcomes = play_swarm(env, act, renderer, args.seed + i, fps=fps, label=label, hold=0.5)
                print(f"{policy_name} episode {i} (seed {args.seed + i}): {outcome_counts(outcomes)}", flush=True)
                rate = video_fps(env.config, fps)
                print(write_video(frames, args.out_dir / f"{name}_ep{i}.mp4", rate), flush=True)
                if args.gif:
                    print(write_video(frames, args.out_dir / f"{name}_ep{i}.gif", rate), flush=True)
                written += frames
    except RenderingUnavailable as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    finally:
        env.close()
    print(contact_sheet(written, args.out_dir / f"{name}_sheet.png"))
    return 0


def _swarm(args: argparse.Namespace):
    """(multi-UAV env, swarm policy, name) of --model (shared by every UAV) or of a baseline per UAV."""
    from uav_mujoco.multi import MultiUavEnv
    from uav_mujoco.multi.evaluation import per_uav, shared_policy

    if args.model is not None:
        from uav_mujoco.agents.pretrained import load_policy

        policy = load_policy(args.model)
        return policy.make_swarm(args.permutation, args.uavs), shared_policy(policy.predict), policy.name
    from uav_mujoco.env.baselines import make_baseline

    env = MultiUavEnv(permutation=args.permutation, n_uavs=args.uavs)
    return env, per_uav(make_baseline(args.policy, env, seed=args.seed)), args.policy


if __name__ == "__main__":
    sys.exit(main())
