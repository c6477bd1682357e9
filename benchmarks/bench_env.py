"""Env speed: step, map build and reset, single process, random actions.

    python benchmarks/bench_env.py [--steps 5000]

Step is timed without resets; the share of a step spent in physics (substeps), the map build and the
rest is measured on the same states. The naive reference, mj_multiRay from the UAV to all 3,375 voxel
centres, is timed in the same run.
"""

from __future__ import annotations

import argparse
import statistics
import time

import gymnasium as gym
import mujoco
import numpy as np
from common import median_ms, report

import uav_mujoco


def step_times(env, steps: int) -> list[float]:
    times = []
    env.reset(seed=0)
    for _ in range(steps):
        action = env.action_space.sample()
        t = time.perf_counter()
        _, _, terminated, truncated, _ = env.step(action)
        times.append(time.perf_counter() - t)
        if terminated or truncated:
            env.reset()
    return times


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--steps", type=int, default=5000)
    args = p.parse_args()
    rows = {}
    for name in ("perm1", "perm6", "complex"):
        env = gym.make(uav_mujoco.ENV_IDS[name]).unwrapped
        env.action_space.seed(0)
        rows[f"{name}: step"] = 1000 * statistics.median(step_times(env, args.steps))
        seeds = iter(range(10_000))
        rows[f"{name}: reset"] = median_ms(lambda: env.reset(seed=next(seeds)), 100)
        if name == "perm6":
            env.reset(seed=1)
            for _ in range(3):
                env.step(13)
            model, data, sensor = env.scene.model, env.data, env.sensor
            rows["perm6: map build alone"] = median_ms(lambda: sensor.observe(data), 3000)
            scratch = mujoco.MjData(model)
            scratch.qpos[:] = data.qpos
            scratch.mocap_pos[:] = data.mocap_pos
            substeps = env.config.substeps
            rows["perm6: physics, all substeps"] = median_ms(lambda: mujoco.mj_step(model, scratch, substeps), 3000)
            centres = env.scene.grid.centre_of(
                sensor.window_origin_index(data.xpos[env.scene.uav_body]) + np.argwhere(np.ones((15, 15, 15)))
            )
            origin = data.xpos[env.scene.uav_body].copy()
            vec = (centres - origin).ravel()
            geomid = np.zeros(len(centres), dtype=np.int32)
            dist = np.zeros(len(centres))
            rows["reference: mj_multiRay to 3,375 voxel centres"] = median_ms(
                lambda: mujoco.mj_multiRay(
                    model, data, origin, vec, None, 1, env.scene.uav_body, geomid, dist, None, len(centres), -1.0
                ),
                300,
            )
    step = rows["perm6: step"]
    rows["perm6: steps/s"] = 1000.0 / step
    rows["perm6: share physics %"] = 100 * rows["perm6: physics, all substeps"] / step
    rows["perm6: share map %"] = 100 * rows["perm6: map build alone"] / step
    rows["perm6: share rest %"] = 100 - rows["perm6: share physics %"] - rows["perm6: share map %"]
    rows["map build / multiRay reference"] = (
        rows["perm6: map build alone"] / rows["reference: mj_multiRay to 3,375 voxel centres"]
    )
    report("env", rows, unit="(ms unless named)")


if __name__ == "__main__":
    main()
