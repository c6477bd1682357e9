"""Forward+backward time of candidate Conv3d extractors on a 1024-sample batch (PPO's minibatch).

    python benchmarks/bench_extractor.py

The chosen design is the first row; the second is its option ``[policy] conv2_padding = 0``, the others
are the alternatives measured to choose it.
"""

from __future__ import annotations

import argparse

import torch
from common import median_ms, report
from torch import nn

from uav_mujoco.cli_help import HelpFormatter
from uav_mujoco.training.allocator import tune_malloc

C, R = nn.Conv3d, nn.ReLU
CANDIDATES = {
    "patch k3 s3 16 -> k3 s2 32 (default)": [C(1, 16, 3, 3, 0), R(), C(16, 32, 3, 2, 1), R()],
    "patch k3 s3 16 -> k3 s2 32 unpadded (conv2_padding = 0)": [C(1, 16, 3, 3, 0), R(), C(16, 32, 3, 2, 0), R()],
    "k3 s2 8 -> k3 s2 16": [C(1, 8, 3, 2, 1), R(), C(8, 16, 3, 2, 1), R()],
    "k3 s1 16 -> k3 s2 32 -> k3 s2 32 (naive)": [
        C(1, 16, 3, 1, 1),
        R(),
        C(16, 32, 3, 2, 1),
        R(),
        C(32, 32, 3, 2, 1),
        R(),
    ],
}


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], formatter_class=HelpFormatter)
    parser.add_argument("--batch", type=int, default=1024, help="maps per forward+backward pass")
    parser.add_argument("--threads", type=int, default=2, help="torch threads")
    parser.add_argument("--repeats", type=int, default=5, help="timed passes per extractor (the median is shown)")
    args = parser.parse_args(argv)
    for flag in ("batch", "threads", "repeats"):
        if getattr(args, flag) < 1:
            parser.error(f"--{flag} must be at least 1, got {getattr(args, flag)}")
    return args


def main(argv: list[str] | None = None) -> None:
    args = parse_args(argv)
    tune_malloc()
    torch.set_num_threads(args.threads)
    batch = torch.randint(0, 2, (args.batch, 1, 15, 15, 15)).float()
    rows = {}
    for name, layers in CANDIDATES.items():
        net = nn.Sequential(*layers, nn.Flatten(), nn.LazyLinear(128), nn.ReLU())
        net(batch[:1])

        def step() -> None:
            net.zero_grad()
            net(batch).sum().backward()

        rows[name] = median_ms(step, args.repeats, warmup=1)
    report("extractor forward+backward, batch 1024", rows)


if __name__ == "__main__":
    main()
