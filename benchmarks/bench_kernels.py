"""What the compiled (numba) kernels buy: reset and step times with them and with the Python references.

    python benchmarks/bench_kernels.py [--resets 40] [--steps 400]

Each configuration runs in its own process (``UAV_MUJOCO_PURE_PYTHON=1`` selects the Python references,
``lattice.compiled.kernels``), on the same seeds, after a warm-up that compiles or loads the kernels;
medians of ``--resets`` resets and ``--steps`` random-action steps per scene. The kernels draw the same
random numbers as the references, so both runs fly the same episodes (``tests/lattice/test_kernels.py``).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time

from common import step_times

from uav_mujoco.cli_help import HelpFormatter

SCENES = ("perm1", "perm6", "complex")


def measure(resets: int, steps: int) -> dict[str, float]:
    """Median reset and step times (ms) per scene in this process."""
    import gymnasium as gym

    import uav_mujoco

    out: dict[str, float] = {}
    for name in SCENES:
        env = gym.make(uav_mujoco.ENV_IDS[name])
        env.reset(seed=0)  # the kernels compile (or load from the cache) here
        times = []
        for i in range(resets):
            start = time.perf_counter()
            env.reset(seed=1 + i)
            times.append(time.perf_counter() - start)
        out[f"{name} reset"] = 1e3 * statistics.median(times)
        env.action_space.seed(0)
        times = step_times(env, steps)
        out[f"{name} step"] = 1e3 * statistics.median(times)
        env.close()
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="bench_kernels.py", description=__doc__, formatter_class=HelpFormatter)
    p.add_argument("--resets", type=int, default=40, help="timed resets per scene")
    p.add_argument("--steps", type=int, default=400, help="timed random-action steps per scene")
    p.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.resets < 1 or args.steps < 1:
        p.error(f"--resets={args.resets} and --steps={args.steps} must be integers >= 1")
    if args.child:
        print(json.dumps(measure(args.resets, args.steps)))
        return 0
    rows = {}
    for label, pure in (("compiled kernels", "0"), ("Python references", "1")):
        env = dict(os.environ, UAV_MUJOCO_PURE_PYTHON=pure)
        cmd = [sys.executable, __file__, "--child", "--resets", str(args.resets), "--steps", str(args.steps)]
        done = subprocess.run(cmd, env=env, capture_output=True, text=True, check=False)
        if done.returncode != 0:
            p.error(f"the {label} run failed: {done.stderr.strip()[-500:]}")
        rows[label] = json.loads(done.stdout.strip().splitlines()[-1])
    compiled, python = rows["compiled kernels"], rows["Python references"]
    print("| ms (median) | compiled kernels | Python references | ratio |")
    print("| --- | --- | --- | --- |")
    for key in compiled:
        print(f"| {key} | {compiled[key]:.2f} | {python[key]:.2f} | {python[key] / compiled[key]:.1f}x |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
