"""Off-policy gradient-step time with SB3's ``DictReplayBuffer`` against ``FloatMapReplayBuffer``.

    python benchmarks/bench_replay.py                 # DQN and DDPG tuned, permutation 6, 1 torch thread
    python benchmarks/bench_replay.py --threads 2

One model per algorithm; its buffer is filled with real transitions, then ``train()`` is timed with the
same stored data behind the two buffer classes, alternating, so that both see the same machine load.
The float buffer converts each sampled uint8 map to float32 once per batch instead of once per
features-extractor pass (five per DDPG/TD3 gradient step, two per DQN step).
"""

from __future__ import annotations

import argparse
import copy
import statistics
import time

from common import report

GRADIENT_STEPS = {"dqn": 4, "ddpg": 6}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--algorithms", default="dqn,ddpg")
    p.add_argument("--permutation", default="perm6")
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--repeats", type=int, default=15)
    args = p.parse_args()

    import torch
    from stable_baselines3.common.buffers import DictReplayBuffer

    from uav_mujoco.agents.allocator import tune_malloc
    from uav_mujoco.agents.factory import build_model, make_vec_env
    from uav_mujoco.agents.presets import load_preset, merge

    tune_malloc()
    torch.set_num_threads(args.threads)
    rows: dict[str, float] = {}
    for algorithm in args.algorithms.split(","):
        preset = merge(load_preset(algorithm, "tuned"), {"map_channels": ["occupancy", "visited"]})
        venv = make_vec_env(args.permutation, preset, seed=0)
        model = build_model(preset, venv, seed=0)
        model.learn(total_timesteps=preset["hyperparameters"].get("learning_starts", 1000) + 500)
        fast = model.replay_buffer
        plain = copy.copy(fast)
        plain.__class__ = DictReplayBuffer  # the same arrays, SB3's sampling
        batch, steps = int(preset["hyperparameters"]["batch_size"]), GRADIENT_STEPS[algorithm]
        times: dict[str, list[float]] = {"DictReplayBuffer": [], "FloatMapReplayBuffer": []}
        for _ in range(args.repeats + 2):
            for name, buffer in (("DictReplayBuffer", plain), ("FloatMapReplayBuffer", fast)):
                model.replay_buffer = buffer
                start = time.perf_counter()
                model.train(gradient_steps=steps, batch_size=batch)
                times[name].append((time.perf_counter() - start) / steps)
        medians = {name: 1000 * statistics.median(t[2:]) for name, t in times.items()}
        for name, value in medians.items():
            rows[f"{algorithm} tuned {args.permutation}, {name}, ms per gradient step"] = value
        rows[f"{algorithm} speed-up"] = medians["DictReplayBuffer"] / medians["FloatMapReplayBuffer"]
        venv.close()
    report(f"off-policy gradient step, {args.threads} torch thread(s)", rows, unit="")


if __name__ == "__main__":
    main()
