"""Env speed: step, map build and reset, single process, random actions.

    python benchmarks/bench_env.py [--steps 5000] [--seconds 5]

Step is timed without resets; the share of a step spent in physics (substeps), the map build, the pose
refresh after the substeps (``mj_kinematics``, so that the map is centred where the step ended) and the
rest is measured on the same states. The naive reference, mj_multiRay from the UAV to all 3,375 voxel
centres, is timed in the same run.

Reset is timed as the env does it (one compiled model re-posed per layout, ``EnvConfig.reuse_model``)
and, as the reference, compiling a new model every reset (``reuse_model=False``); both give the same
episodes. "random, resets included" is the rate of a loop of random actions that resets whenever an
episode ends (terminated, or the time limit), for ``--seconds`` per scene.

Peers in the same run, where installed (they are not dependencies; ``pip install --no-deps pyflyt==0.29.0
pybullet pettingzoo``: PyFlyt pins numpy<2 but runs on numpy 2 here): PyFlyt's QuadX-Waypoints-v4 under
the same random-action loop; crazyflow's DroneReachPos-v0 at n = 1 (JAX; installed in a separate
interpreter, ``python -m venv V && V/bin/pip install crazyflow``, named by ``--crazyflow-python V/bin/python``
or ``$CRAZYFLOW_PYTHON``), through ``benchmarks/peer_crazyflow.py``, run right after ours.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import time
from pathlib import Path

import gymnasium as gym
import mujoco
import numpy as np
from common import median_ms, report, step_times

import uav_mujoco
from uav_mujoco.cli_help import HelpFormatter


def random_rate(env: gym.Env, seconds: float) -> float:
    """Env steps/s of random actions, resets included (``env`` under its TimeLimit)."""
    env.action_space.seed(0)
    env.reset(seed=0)
    steps, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        _, _, terminated, truncated, _ = env.step(env.action_space.sample())
        steps += 1
        if terminated or truncated:
            env.reset()
    return steps / (time.perf_counter() - start)


def pyflyt_rate(seconds: float) -> float | None:
    try:
        import PyFlyt.gym_envs  # noqa: F401  (registers the ids)
    except ImportError:
        return None
    env = gym.make("PyFlyt/QuadX-Waypoints-v4")
    try:
        return random_rate(env, seconds)
    finally:
        env.close()


def crazyflow_rate(python: str | None, seconds: float) -> float | None:
    if not python:
        return None
    script = Path(__file__).with_name("peer_crazyflow.py")
    out = subprocess.run(
        [python, str(script), "--seconds", str(seconds)], capture_output=True, text=True, check=True, timeout=600
    )
    return float(json.loads(out.stdout.strip().splitlines()[-1])["steps_per_s"])


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=HelpFormatter)
    p.add_argument("--steps", type=int, default=5000, help="timed steps per scene (step and reset times)")
    p.add_argument("--seconds", type=float, default=5.0, help="per scene, for the rates with resets")
    p.add_argument(
        "--crazyflow-python",
        default=os.environ.get("CRAZYFLOW_PYTHON"),
        help="an interpreter with crazyflow installed (default: $CRAZYFLOW_PYTHON; none: no crazyflow row)",
    )
    args = p.parse_args()
    rows = {}
    for name in ("perm1", "perm6", "complex"):
        env = gym.make(uav_mujoco.ENV_IDS[name]).unwrapped
        env.action_space.seed(0)
        rows[f"{name}: step"] = 1000 * statistics.median(step_times(env, args.steps))
        seeds = iter(range(10_000))
        rows[f"{name}: reset"] = median_ms(lambda: env.reset(seed=next(seeds)), 300)
        if name != "perm1":
            compiled = uav_mujoco.UavNavEnv(permutation=name, reuse_model=False)
            rows[f"{name}: reset, new model compiled each time (reference)"] = median_ms(
                lambda: compiled.reset(seed=next(seeds)), 100
            )
        rows[f"{name}: random steps/s, resets included"] = random_rate(gym.make(uav_mujoco.ENV_IDS[name]), args.seconds)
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
            rows["perm6: pose refresh (mj_kinematics)"] = median_ms(lambda: mujoco.mj_kinematics(model, scratch), 3000)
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
    rows["perm6: share pose refresh %"] = 100 * rows["perm6: pose refresh (mj_kinematics)"] / step
    shares = ("physics", "map", "pose refresh")
    rows["perm6: share rest %"] = 100 - sum(rows[f"perm6: share {name} %"] for name in shares)
    rows["map build / multiRay reference"] = (
        rows["perm6: map build alone"] / rows["reference: mj_multiRay to 3,375 voxel centres"]
    )
    peer = pyflyt_rate(args.seconds)
    if peer is None:
        print("PyFlyt not installed: no peer in this run")
    else:
        rows["PyFlyt QuadX-Waypoints-v4: random steps/s, resets included"] = peer
        rows["perm6 / PyFlyt (random steps/s, resets included)"] = rows["perm6: random steps/s, resets included"] / peer
    crazyflow = crazyflow_rate(args.crazyflow_python, args.seconds)
    if crazyflow is None:
        print("no --crazyflow-python: no crazyflow row in this run")
    else:
        rows["crazyflow DroneReachPos-v0 (n = 1): random steps/s, resets included"] = crazyflow
        rows["perm6 / crazyflow (random steps/s, resets included)"] = (
            rows["perm6: random steps/s, resets included"] / crazyflow
        )
    report("env", rows, unit="(ms unless named)")


if __name__ == "__main__":
    main()
