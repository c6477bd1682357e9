"""What several UAVs in one arena cost: reset and step times of the multi-UAV env for N UAVs, and UAV-steps
per second with resets included, beside the single-UAV env measured in the same run.

    python benchmarks/bench_multi.py [--uavs 1,2,4,8,16] [--permutation perm6] [--resets 20] [--steps 300]

Random discrete actions for every flying UAV; an episode that has no UAV left is reset (inside the timed
UAV-steps/s loop). Medians; "per UAV" divides a step's time by the UAVs that flew in it.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time

from uav_mujoco.cli_help import HelpFormatter


def reset_ms(env, resets: int) -> float:
    """Median ms of ``resets`` seeded resets, after one that compiles or loads the kernels."""
    env.reset(seed=0)
    times = []
    for i in range(resets):
        t = time.perf_counter()
        env.reset(seed=1 + i)
        times.append(time.perf_counter() - t)
    return 1e3 * statistics.median(times)


def measure_multi(permutation: str, n: int, resets: int, steps: int) -> dict[str, float]:
    import numpy as np

    from uav_mujoco.multi import parallel_env

    env = parallel_env(permutation, n_uavs=n, algorithm="dqn")
    reset = reset_ms(env, resets)
    rng = np.random.default_rng(0)
    step_ms, per_uav_ms, uav_steps = [], [], 0
    env.reset(seed=100)
    start = time.perf_counter()
    for _ in range(steps):
        if not env.agents:
            env.reset()
        flying = list(env.agents)
        t = time.perf_counter()
        env.step({a: int(rng.integers(27)) for a in flying})
        elapsed = time.perf_counter() - t
        step_ms.append(1e3 * elapsed)
        per_uav_ms.append(1e3 * elapsed / len(flying))
        uav_steps += len(flying)
    total = time.perf_counter() - start
    env.close()
    return {
        "reset ms": reset,
        "step ms": statistics.median(step_ms),
        "step ms per UAV": statistics.median(per_uav_ms),
        "UAV-steps/s": uav_steps / total,
    }


def measure_single(permutation: str, resets: int, steps: int) -> dict[str, float]:
    """The same loop on the single-UAV env itself (``UavNavEnv``, no wrappers), for the ratio column."""
    import numpy as np

    from uav_mujoco.env.nav_env import UavNavEnv

    env = UavNavEnv(permutation=permutation, algorithm="dqn", max_episode_steps=10_000)
    reset = reset_ms(env, resets)
    rng = np.random.default_rng(0)
    step_ms, done, limit = [], False, env.config.max_episode_steps
    env.reset(seed=100)
    count = 0
    start = time.perf_counter()
    for _ in range(steps):
        if done:
            env.reset()
            count = 0
        t = time.perf_counter()
        _, _, done, _, _ = env.step(int(rng.integers(27)))
        step_ms.append(1e3 * (time.perf_counter() - t))
        count += 1
        done = done or count >= limit
    total = time.perf_counter() - start
    return {"reset ms": reset, "step ms": statistics.median(step_ms), "UAV-steps/s": steps / total}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="bench_multi.py", description=__doc__, formatter_class=HelpFormatter)
    p.add_argument("--uavs", default="1,2,4,8,16", help="comma-separated UAV counts")
    p.add_argument(
        "--permutation",
        default="perm6",
        choices=("perm1", "perm2", "perm3", "perm4", "perm5", "perm6", "complex"),
        help="the scene",
    )
    p.add_argument("--resets", type=int, default=20, help="timed resets per count")
    p.add_argument("--steps", type=int, default=300, help="timed env steps per count")
    args = p.parse_args(argv)
    try:
        counts = [int(v) for v in args.uavs.split(",") if v.strip()]
    except ValueError:
        p.error(f"--uavs={args.uavs!r} is invalid: give comma-separated integers")
    if not counts or min(counts) < 1 or args.resets < 1 or args.steps < 1:
        p.error("--uavs counts, --resets and --steps must be integers >= 1")
    reference = measure_single(args.permutation, args.resets, args.steps)
    print(f"{args.permutation}, medians; the single-UAV env is measured in the same run")
    print("| UAVs | reset ms | step ms | step ms per UAV | UAV-steps/s | per-UAV step / single-UAV step |")
    print("| --- | --- | --- | --- | --- | --- |")
    print(
        f"| single-UAV env | {reference['reset ms']:.2f} | {reference['step ms']:.2f} | {reference['step ms']:.2f} | "
        f"{reference['UAV-steps/s']:,.0f} | 1.00 |"
    )
    for n in counts:
        row = measure_multi(args.permutation, n, args.resets, args.steps)
        ratio = row["step ms per UAV"] / reference["step ms"]
        print(
            f"| {n} | {row['reset ms']:.2f} | {row['step ms']:.2f} | {row['step ms per UAV']:.2f} | "
            f"{row['UAV-steps/s']:,.0f} | {ratio:.2f} |",
            flush=True,
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
