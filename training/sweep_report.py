"""Write (or rewrite) the multi-seed report of a sweep folder: report.md, report.json, curves_<metric>.png.

    python training/sweep_report.py runs/sweeps/three_seeds

Per algorithm x preset x override x permutation: the mean over seeds of the final evaluation's success,
collision rate and SPL with a 95 % bootstrap confidence interval (and the interquartile mean from 5 seeds
on); learning curves with shaded intervals. Unfinished trials are listed and left out of the statistics.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from uav_mujoco.cli_help import HelpFormatter

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="sweep_report.py", description=__doc__, formatter_class=HelpFormatter)
    p.add_argument("sweep", type=Path, help="a sweep folder written by training/sweep.py")
    args = p.parse_args(argv)
    if not (args.sweep / "sweep.json").exists():
        p.error(f"{args.sweep} is not a sweep folder: it holds no sweep.json")
    from uav_mujoco.training.sweep_report import write_report

    path = write_report(args.sweep)
    print(path.read_text(), end="")
    print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
