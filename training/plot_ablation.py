"""Curriculum ablation figure: evaluation success against total env steps, through the curriculum versus
trained on the last permutation from the start (the paper's "straight to Phase 3" comparison).

    python training/plot_ablation.py --curriculum runs/A/ppo/eval.csv --direct runs/B/ppo/eval.csv \\
        --out results/ablation/ppo_curriculum_vs_direct.png
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from uav_mujoco.cli_help import HelpFormatter


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=HelpFormatter)
    p.add_argument("--curriculum", type=Path, required=True, help="eval.csv of the curriculum run")
    p.add_argument("--direct", type=Path, required=True, help="eval.csv of the run on the last stage only")
    p.add_argument("--out", type=Path, required=True, help="PNG file to write")
    args = p.parse_args(argv)
    for path in (args.curriculum, args.direct):
        if not path.exists():
            p.error(f"{path} does not exist")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from uav_mujoco.atomic import atomic_path
    from uav_mujoco.training.run_state import load_rows

    curriculum, direct = load_rows(args.curriculum), load_rows(args.direct)
    last = curriculum[-1]["permutation"]
    fig, ax = plt.subplots(figsize=(6.4, 4.0), dpi=100)
    on_last = [r for r in curriculum if r["permutation"] == last]
    lines = (
        (curriculum, "0.7", "o", 2, "curriculum, on each stage's permutation"),
        (on_last, "C0", "o", 4, f"curriculum, on {last}"),
        (direct, "C3", "s", 3, f"{direct[0]['permutation']} from the start"),
    )
    for rows, colour, marker, size, label in lines:
        xs, ys = [int(r["timesteps"]) for r in rows], [float(r["success_rate"]) for r in rows]
        ax.plot(xs, ys, color=colour, marker=marker, markersize=size, label=label)
    ax.set_ylim(-0.02, 1.02)
    ax.set_xlabel("total environment steps")
    ax.set_ylabel("evaluation success rate (20 episodes)")
    ax.set_title(f"{curriculum[0]['algorithm'].upper()}: curriculum vs. {last} from the start")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(args.out) as tmp:
        fig.savefig(tmp, format="png")
    print(args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
