"""Draw a run folder's training curves again from what it keeps: ``<algo>/eval.csv`` (and the baselines'
levels in ``baselines.json``, where the run wrote them). The figures are the ones a training run draws when
it ends (``uav_mujoco.training.plots``): ``<algo>/plots/<algo>_<metric>.png`` per algorithm and
``plots/run_<metric>.png`` for the run. Evidence folders keep only their CSV and JSON files; this makes
their figures.

    python training/plot_runs.py results/evidence/dqn_len03
    python training/plot_runs.py results/evidence/*              # every evidence folder
    python training/plot_runs.py runs/20261212-130000 --out-dir outputs/plots
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from uav_mujoco.agents.preset import ALGORITHMS
from uav_mujoco.cli_help import HelpFormatter


def run_rows(folder: Path) -> dict[str, list[dict]]:
    """Each algorithm's evaluation rows in ``folder`` (its ``<algo>/eval.csv``), those with rows only."""
    from uav_mujoco.training.run_state import load_rows

    rows = {a: load_rows(folder / a / "eval.csv") for a in ALGORITHMS}
    return {a: r for a, r in rows.items() if r}


def plot_folder(folder: Path, out_dir: Path) -> list[Path]:
    """The figures of run ``folder`` under ``out_dir`` (the folder itself by default); none without rows."""
    from uav_mujoco.training.plots import plot_curves, plot_run

    results = run_rows(folder)
    written = []
    for algorithm, rows in results.items():
        written += plot_curves(rows, out_dir / algorithm / "plots", algorithm)
    if results:
        baselines = folder / "baselines.json"
        references = json.loads(baselines.read_text()) if baselines.exists() else None
        written += plot_run(results, out_dir / "plots", references, title=folder.name)
    return written


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=HelpFormatter)
    p.add_argument("folders", nargs="+", type=Path, help="run or evidence folders (holding <algo>/eval.csv)")
    p.add_argument(
        "--out-dir", type=Path, default=None, help="where to write (a subfolder per run); default: in each folder"
    )
    args = p.parse_args(argv)
    missing = [str(f) for f in args.folders if not f.is_dir()]
    if missing:
        p.error(f"not a folder: {', '.join(missing)}")
    count = 0
    for folder in args.folders:
        out = folder if args.out_dir is None else args.out_dir / folder.name
        written = plot_folder(folder, out)
        count += len(written)
        if not written:
            print(f"{folder}: no <algo>/eval.csv, nothing drawn")
    print(f"{count} figures written")
    return 0


if __name__ == "__main__":
    sys.exit(main())
