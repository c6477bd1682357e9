"""Rendering speed at 640x480: frames per second with and without the overlays, per camera.

    python benchmarks/bench_render.py [--frames 60]
"""
from __future__ import annotations

import argparse

import gymnasium as gym
from common import median_ms, report

import uav_mujoco
from uav_mujoco.recording import Overlays, RolloutRenderer


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--frames", type=int, default=60)
    args = p.parse_args()
    env = gym.make(uav_mujoco.ENV_IDS["perm6"])
    env.reset(seed=0)
    for _ in range(3):
        env.step(13)
    rows = {}
    for camera in ("chase", "overview", "fpv"):
        for label, overlays in (("overlays", Overlays(astar=True)),
                                ("overlays, wire voxels", Overlays(astar=True, voxel_style="wire")),
                                ("plain", Overlays(False, False, False))):
            with RolloutRenderer(env, 640, 480, camera, overlays) as r:
                ms = median_ms(r.frame, args.frames)
                rows[f"{camera}, {label}: fps"] = 1000.0 / ms
                if label.startswith("overlays"):
                    rows[f"{camera}, overlay geoms"] = r.added_geoms
    report("render 640x480", rows, unit="")


if __name__ == "__main__":
    main()
