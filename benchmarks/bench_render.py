"""Rendering speed at 640x480: frames per second with and without the overlays, per camera, and the
cost of a smooth captioned video (25 frames per simulated second) per second of video.

    python benchmarks/bench_render.py [--frames 60] [--episodes 3]
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
from common import median_ms, report

import uav_mujoco
from uav_mujoco.cli_help import HelpFormatter
from uav_mujoco.env.baselines import make_baseline
from uav_mujoco.env.nav_env import make_env
from uav_mujoco.render.recording import Overlays, RolloutRenderer
from uav_mujoco.render.videos import play_episode, video_fps


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=HelpFormatter)
    p.add_argument("--frames", type=int, default=60, help="frames timed per camera and overlay setting")
    p.add_argument("--episodes", type=int, default=3, help="A* episodes recorded for the video-cost figure")
    args = p.parse_args()
    env = gym.make(uav_mujoco.ENV_IDS["perm6"])
    env.reset(seed=0)
    for _ in range(3):
        env.step(13)
    rows = {}
    for camera in ("chase", "overview", "fpv"):
        for label, overlays in (
            ("overlays", Overlays(astar=True)),
            ("overlays, wire voxels", Overlays(astar=True, voxel_style="wire")),
            ("plain", Overlays(False, False, False)),
        ):
            with RolloutRenderer(env, 640, 480, camera, overlays) as r:
                ms = median_ms(r.frame, args.frames)
                rows[f"{camera}, {label}: fps"] = 1000.0 / ms
                if label.startswith("overlays"):
                    rows[f"{camera}, overlay geoms"] = r.added_geoms
    report("render 640x480", rows, unit="")
    report(
        "smooth video 640x480 (A* follower, perm 6, chase camera, all overlays, captions)",
        smooth_video_cost(args.episodes),
        unit="",
    )


def smooth_video_cost(episodes: int) -> dict[str, float]:
    """Wall seconds to render one second of video, smooth (25 fps) and one frame per step, median."""
    env = make_env("perm6")
    follower = make_baseline("astar", env)
    rows = {}
    for label, fps in (("smooth 25 fps", 25.0), ("one frame per step", None)):
        costs = []
        with RolloutRenderer(env, 640, 480, "chase", Overlays(astar=True)) as r:
            for i in range(episodes):
                start = time.perf_counter()
                frames, _ = play_episode(env, follower, r, 5_000_000 + i, follower.reset, fps=fps, label="astar")
                costs.append((time.perf_counter() - start) / (len(frames) / video_fps(env.unwrapped.config, fps)))
        costs.sort()
        rows[f"{label}: wall s per video s"] = costs[len(costs) // 2]
    return rows


if __name__ == "__main__":
    main()
