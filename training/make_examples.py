"""Regenerate the committed example images under renders/ (the only command that writes there).

    python training/make_examples.py                 # every example
    python training/make_examples.py --only previews # or: gifs, videos

Previews of the three scene kinds (seed 0, the UAV at the free point nearest the arena's centre) and
one-episode gifs of the A* follower, of each committed policy in results/policies/ and of the shared
policy flying four UAVs, on episode seeds
outside training and the trainer's evaluation: smooth (real time), captioned, the outcome on the last
frame; and for the manual, smooth 25 fps mp4s of each committed policy's episodes (renders/videos/). Every
other tool writes under outputs/ by default.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from uav_mujoco.cli_help import HelpFormatter

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

RENDERS = ROOT / "renders"
PREVIEWS = (("empty", 0), ("static", 0), ("complex", 4))
"""(scene kind, movers) of each preview."""
GIFS = (
    # (name, policy: a baseline name or a policy folder, permutation, episode seed)
    ("astar_perm4", "astar", "perm4", 5_000_001),
    *(
        (f"{algo}_{perm}", f"results/policies/{algo}", perm, 5_000_003)
        for algo in ("ppo", "dqn", "ddpg")
        for perm in ("perm6", "complex")
    ),
)
SWARM_GIFS = (
    # (name, policy folder, permutation, UAVs, episode seed)
    ("multi_perm6_uavs4", "results/policies/multi", "perm6", 4, 5_000_003),
)
"""Gifs of the shared policy flying several UAVs in one arena (overview camera, a trail per UAV)."""
SWARM_GIF_SIZE = (320, 240)
GIF_SIZE = (224, 168)
GIF_FPS = 8.0
"""Frames per simulated second of the example gifs (real time; fewer than the videos' 25 keeps them small)."""
GIF_HEAD, GIF_TAIL = 10.0, 3.0
"""A longer episode keeps its first GIF_HEAD and last GIF_TAIL seconds (the caption's step count shows
the cut): the gifs stay a few MB in all."""
VIDEOS = tuple(row for row in GIFS if row[1] != "astar")
"""The manual's videos (renders/videos/<name>.mp4): each committed policy's gif episode, whole, smooth."""
VIDEO_SIZE = (480, 360)
VIDEO_FPS = 25.0


def make_previews(out: Path) -> list[Path]:
    import numpy as np

    from uav_mujoco.preview import preview_frame, save_png
    from uav_mujoco.scene.build import build_scene
    from uav_mujoco.scene.config import SceneConfig

    written = []
    for kind, movers in PREVIEWS:
        scene = build_scene(SceneConfig(kind=kind, n_movers=movers), np.random.default_rng(0))
        frame = preview_frame(scene)
        written.append(save_png(frame, out / f"preview_{kind}.png"))
    return written


def make_gifs(out: Path) -> list[Path]:
    from uav_mujoco.agents.evaluation import flight, outcome
    from uav_mujoco.env.baselines import BASELINES
    from uav_mujoco.render.recording import Overlays, RolloutRenderer
    from uav_mujoco.render.videos import play_episode, video_fps, write_video

    written = []
    for name, source, permutation, seed in GIFS:
        env, policy, on_start, _ = flight(source if source in BASELINES else ROOT / source, permutation)
        label = f"{name.split('_')[0]} | {permutation}"
        with RolloutRenderer(env, *GIF_SIZE, "chase", Overlays(astar=source == "astar")) as renderer:
            frames, info = play_episode(env, policy, renderer, seed, on_start, fps=GIF_FPS, label=label, hold=1.0)
        env.close()
        rate = video_fps(env.unwrapped.config, GIF_FPS)
        head, tail = int(GIF_HEAD * rate), int(GIF_TAIL * rate)
        if len(frames) > head + tail:
            frames = frames[:head] + frames[-tail:]
        path = write_video(frames, out / f"{name}.gif", fps=rate)
        print(f"{path}  ({len(frames)} frames, {outcome(info)})", flush=True)
        written.append(path)
    return written


def make_swarm_gifs(out: Path) -> list[Path]:
    from uav_mujoco.agents.pretrained import load_policy
    from uav_mujoco.multi.evaluation import shared_policy
    from uav_mujoco.render.swarm_video import SwarmRenderer, outcome_counts, play_swarm
    from uav_mujoco.render.videos import video_fps, write_video

    written = []
    for name, source, permutation, n, seed in SWARM_GIFS:
        policy = load_policy(ROOT / source)
        env = policy.make_swarm(permutation, n)
        with SwarmRenderer(env, *SWARM_GIF_SIZE) as renderer:
            label = f"shared {policy.algorithm} x{n} | {permutation}"
            frames, outcomes = play_swarm(env, shared_policy(policy.predict), renderer, seed, GIF_FPS, label, hold=1.0)
        env.close()
        path = write_video(frames, out / f"{name}.gif", fps=video_fps(env.config, GIF_FPS))
        print(f"{path}  ({len(frames)} frames, {outcome_counts(outcomes)})", flush=True)
        written.append(path)
    return written


def make_videos(out: Path) -> list[Path]:
    from uav_mujoco.agents.evaluation import flight, outcome
    from uav_mujoco.render.recording import RolloutRenderer
    from uav_mujoco.render.videos import play_episode, video_fps, write_video

    written = []
    for name, source, permutation, seed in VIDEOS:
        env, policy, on_start, _ = flight(ROOT / source, permutation)
        label = f"{name.split('_')[0]} | {permutation}"
        with RolloutRenderer(env, *VIDEO_SIZE, "chase") as renderer:
            frames, info = play_episode(env, policy, renderer, seed, on_start, fps=VIDEO_FPS, label=label, hold=1.0)
        env.close()
        path = write_video(frames, out / "videos" / f"{name}.mp4", fps=video_fps(env.unwrapped.config, VIDEO_FPS))
        print(f"{path}  ({len(frames)} frames, {outcome(info)})", flush=True)
        written.append(path)
    return written


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="make_examples.py", description=__doc__, formatter_class=HelpFormatter)
    p.add_argument("--only", choices=("previews", "gifs", "videos"), help="regenerate one kind of example")
    p.add_argument("--out", type=Path, default=RENDERS, help="folder (default: the committed renders/)")
    args = p.parse_args(argv)
    if args.only in (None, "previews"):
        for path in make_previews(args.out):
            print(path, flush=True)
    if args.only in (None, "gifs"):
        make_gifs(args.out)
        make_swarm_gifs(args.out)
    if args.only in (None, "videos"):
        make_videos(args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
