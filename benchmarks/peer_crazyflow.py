"""Random-action steps/s of crazyflow's DroneReachPos-v0 at n = 1 (a peer for bench_env.py).

    /path/to/venv/bin/python benchmarks/peer_crazyflow.py [--seconds 5]

Runs in an interpreter where crazyflow is installed (it needs JAX; ``python -m venv V && V/bin/pip
install crazyflow``), not in the project's. The vector env resets itself (Gymnasium's next-step
autoreset), so the loop's rate includes resets, as in bench_env.py's random loops. The first steps
(JAX compilation) run untimed. Prints one JSON line.
"""

from __future__ import annotations

import argparse
import json
import time

import gymnasium as gym
import numpy as np

from uav_mujoco.cli_help import HelpFormatter


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=HelpFormatter)
    p.add_argument("--seconds", type=float, default=5.0, help="seconds of random actions timed")
    args = p.parse_args()
    import crazyflow  # noqa: F401  (registers the ids)
    import crazyflow.envs  # noqa: F401

    env = gym.make_vec("DroneReachPos-v0", num_envs=1, device="cpu")
    env.action_space.seed(0)
    env.reset(seed=0)
    for _ in range(200):  # compilation and warm-up
        env.step(np.asarray(env.action_space.sample()))
    steps, start = 0, time.perf_counter()
    while time.perf_counter() - start < args.seconds:
        env.step(np.asarray(env.action_space.sample()))
        steps += 1
    rate = steps / (time.perf_counter() - start)
    print(json.dumps({"peer": "crazyflow DroneReachPos-v0 (n = 1)", "steps_per_s": rate}))
    env.close()


if __name__ == "__main__":
    main()
