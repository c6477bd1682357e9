"""Scene build + compile time per kind, and the cost of advancing the movers.

    python benchmarks/bench_scene.py [--repeats 30]

Each figure is the median over fresh seeds; 'compile only' times spec.compile() of an already built
spec, the reference MuJoCo cost inside a build. "into a reused model" builds the same scenes into one
compiled model re-posed per layout (``scene_reuse.ReusedModel``), as the env does at every reset.
"""

from __future__ import annotations

import argparse
import itertools

import numpy as np
from common import median_ms, report

from uav_mujoco.cli_help import HelpFormatter
from uav_mujoco.scene.build import build_scene
from uav_mujoco.scene.config import SceneConfig
from uav_mujoco.scene.reuse import ReusedModel


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=HelpFormatter)
    p.add_argument("--repeats", type=int, default=30, help="builds timed per scene (the median is shown)")
    args = p.parse_args()
    rows = {}
    for kind, movers in (("empty", 0), ("static", 0), ("static", 10), ("complex", 10)):
        config = SceneConfig(kind=kind, n_movers=movers)
        seeds = itertools.count()
        rows[f"build {kind}, {movers} movers"] = median_ms(
            lambda: build_scene(config, np.random.default_rng(next(seeds))), args.repeats
        )
        reuse = ReusedModel(config)
        rows[f"build {kind}, {movers} movers, into a reused model"] = median_ms(
            lambda: build_scene(config, np.random.default_rng(next(seeds)), reuse=reuse), 10 * args.repeats
        )
    scene = build_scene(SceneConfig(kind="complex", n_movers=10), np.random.default_rng(0))
    rows["compile only, complex"] = median_ms(scene.spec.compile, args.repeats)
    movers = scene.movers
    rows["advance 10 movers (one control step)"] = median_ms(lambda: movers.advance(0.2), 2000)
    report("scene", rows)


if __name__ == "__main__":
    main()
