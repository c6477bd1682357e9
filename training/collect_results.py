"""Copy the small, reviewable part of run folders (configs, evaluations, plots) into the repository.

    python training/collect_results.py runs/A runs/B --out results/evidence

Per run: config.json, command.txt, summary.json, baselines.json, the run-level plots and, per algorithm,
eval.csv and its plots. Models,
checkpoints and logs stay in the run folder. Also writes <out>/summary.md, a table of each stage's
best and last evaluation (rows of runs collected earlier are kept).
"""

from __future__ import annotations

import argparse
import shutil
from pathlib import Path

from uav_mujoco.cli_help import HelpFormatter
from uav_mujoco.training.plots import plot_curves
from uav_mujoco.training.run_state import load_rows


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=HelpFormatter)
    p.add_argument("runs", nargs="+", type=Path)
    p.add_argument("--out", type=Path, required=True, help="Markdown file to write")
    args = p.parse_args()
    lines = [
        "| run | algorithm | stage | steps | best success | last success | last collision (static/dynamic) "
        "| last SPL | wall time (s) |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for run in args.runs:
        if not (run / "config.json").exists():
            p.error(f"{run} is not a run folder (no config.json)")
        target = args.out / run.name
        target.mkdir(parents=True, exist_ok=True)
        for name in ("config.json", "command.txt", "summary.json", "baselines.json"):
            if (run / name).exists():
                shutil.copy2(run / name, target / name)
        for figure in sorted((run / "plots").glob("run_*.png")):  # the run-level figures
            (target / "plots").mkdir(exist_ok=True)
            shutil.copy2(figure, target / "plots" / figure.name)
        for algo_dir in sorted(d for d in run.iterdir() if (d / "eval.csv").exists()):
            dest = target / algo_dir.name
            dest.mkdir(parents=True, exist_ok=True)
            shutil.copy2(algo_dir / "eval.csv", dest / "eval.csv")
            rows = load_rows(algo_dir / "eval.csv")
            plot_curves(rows, dest / "plots", algo_dir.name)  # from every row, also of an interrupted run
            for stage in dict.fromkeys(r["permutation"] for r in rows):
                mine = [r for r in rows if r["permutation"] == stage]
                last = mine[-1]
                best = max(float(r["success_rate"]) for r in mine)
                lines.append(
                    f"| {run.name} | {algo_dir.name} | {stage} | {last['stage_timesteps']} | {best:.2f} | "
                    f"{float(last['success_rate']):.2f} | {float(last['static_collision_rate']):.2f}/"
                    f"{float(last['dynamic_collision_rate']):.2f} | {float(last['spl']):.2f} | "
                    f"{last['wall_time']} |"
                )
    summary = args.out / "summary.md"
    if summary.exists():  # rows of runs collected earlier stay, those of the runs collected now are replaced
        names = {run.name for run in args.runs}
        kept = [ln for ln in summary.read_text().splitlines()[2:] if ln.split("|")[1].strip() not in names]
        lines[2:2] = kept
    summary.write_text("\n".join(lines) + "\n")
    print((args.out / "summary.md").read_text())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
