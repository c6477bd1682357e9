"""Timing helpers for the benchmark scripts: medians over repeats, printed as a table and JSON."""

from __future__ import annotations

import json
import statistics
import time
from typing import Callable


def median_ms(fn: Callable[[], object], repeats: int, warmup: int = 3) -> float:
    for _ in range(warmup):
        fn()
    samples = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        samples.append(time.perf_counter() - t)
    return 1000.0 * statistics.median(samples)


def continued_stage(permutation: str) -> bool:
    """Whether the curriculum trains ``permutation`` from trained weights: permutation 1 is its first stage
    (new weights), every other one follows a stage (``factory.set_stage_schedule``'s ``continued``)."""
    return permutation != "perm1"


def report(title: str, rows: dict[str, float], unit: str = "ms") -> None:
    print(f"## {title}")
    width = max(len(k) for k in rows)
    for key, value in rows.items():
        print(f"{key:<{width}}  {value:10.3f} {unit}")
    print(json.dumps({"benchmark": title, "unit": unit, "results": {k: round(v, 4) for k, v in rows.items()}}))


def step_times(env, steps: int) -> list[float]:
    """Seconds of each of ``steps`` random-action steps from ``reset(seed=0)``, resetting where an episode ends."""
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
