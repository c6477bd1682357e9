"""End-to-end ``learn()`` throughput (env steps/s) of PPO, DQN and DDPG with the default extractor.

    python benchmarks/bench_train.py [--steps-ppo 16384] [--steps-offpolicy 3000] [--no-tune]

Paper hyperparameters (Table II presets), permutation 1, this machine; torch threads = 2.
The first rollout/learning_starts part is timed too, so the figures are end to end.
"""

from __future__ import annotations

import argparse
import json
import time

import torch

from uav_mujoco.agents.allocator import tune_malloc
from uav_mujoco.agents.factory import build_model, make_vec_env
from uav_mujoco.agents.presets import load_preset, merge


def measure(algorithm: str, steps: int, seed: int = 0, **preset_changes) -> float:
    preset = merge(load_preset(algorithm), preset_changes) if preset_changes else load_preset(algorithm)
    venv = make_vec_env("perm1", preset, seed)
    model = build_model(preset, venv, seed)
    start = time.perf_counter()
    model.learn(total_timesteps=steps)
    rate = model.num_timesteps / (time.perf_counter() - start)
    venv.close()
    return rate


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--steps-ppo", type=int, default=16384)
    p.add_argument("--steps-offpolicy", type=int, default=3000)
    p.add_argument("--algorithms", default="ppo,dqn,ddpg")
    p.add_argument("--no-tune", action="store_true", help="leave glibc malloc at its defaults")
    args = p.parse_args()
    tuned = False if args.no_tune else tune_malloc()
    torch.set_num_threads(2)
    results = {}
    for algorithm in args.algorithms.split(","):
        steps = args.steps_ppo if algorithm == "ppo" else args.steps_offpolicy
        results[algorithm] = round(measure(algorithm, steps), 1)
        print(f"{algorithm}: {results[algorithm]} env-steps/s", flush=True)
    print(json.dumps({"malloc_tuned": tuned, "env_steps_per_s": results}))


if __name__ == "__main__":
    main()
