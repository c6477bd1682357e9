"""A markdown table of success rates with 95 % intervals (and SPL) from evaluate.py's JSON files.

    python training/evaluate.py --model ppo --model dqn --model ddpg --baselines astar,local-astar,greedy \\
        --permutations all --episodes 300 --split test --out results/evaluation/committed_test
    python training/results_table.py results/evaluation/committed_test.json

One row per policy, one column per permutation: "success [low, high] (SPL)", in the files' order. Rows of
``evaluate.py --uavs`` get a column per permutation and UAV count ("perm6 x4"), each cell with the UAV-UAV
collision rate after the SPL.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from uav_mujoco.cli_help import HelpFormatter


def table(rows: list[dict], labels: dict[str, str] | None = None) -> str:
    labels = labels or {}
    policies = list(dict.fromkeys(r["policy"] for r in rows))
    scene_of = lambda r: r["permutation"] + (f" x{r['n_uavs']}" if "n_uavs" in r else "")  # noqa: E731
    scenes = list(dict.fromkeys(scene_of(r) for r in rows))
    cell = {(r["policy"], scene_of(r)): r for r in rows}
    lines = ["| policy | " + " | ".join(scenes) + " |", "| --- |" + " --- |" * len(scenes)]
    for policy in policies:
        cells = []
        for scene in scenes:
            r = cell.get((policy, scene))
            cells.append(
                "" if r is None else
                f"{r['success_rate']:.2f} [{r['success_ci95_low']:.2f}, {r['success_ci95_high']:.2f}] ({r['spl']:.2f})"
                + (f" {r['uav_collision_rate']:.3f}" if "uav_collision_rate" in r else "")
            )  # fmt: skip
        lines.append(f"| {labels.get(policy, policy)} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="results_table.py", description=__doc__, formatter_class=HelpFormatter)
    p.add_argument("files", nargs="+", type=Path, help="JSON files written by evaluate.py --out")
    p.add_argument("--label", action="append", default=[], metavar="POLICY=TEXT", help="a row's label (repeatable)")
    args = p.parse_args(argv)
    rows: list[dict] = []
    for path in args.files:
        if not path.exists():
            p.error(f"{path} does not exist: give JSON files written by evaluate.py --out")
        data = json.loads(path.read_text())
        if "rows" not in data:
            p.error(f"{path} is not an evaluate.py output (no 'rows')")
        rows += data["rows"]
    labels = dict(item.split("=", 1) for item in args.label if "=" in item)
    print(table(rows, labels))
    return 0


if __name__ == "__main__":
    sys.exit(main())
