"""Multi-seed report of a sweep: per algorithm x preset x override x permutation, the mean and a 95 %
bootstrap confidence interval over seeds of the final success, collision rate and SPL (and the
interquartile mean from 5 seeds on), learning curves with shaded intervals, a Markdown table and PNGs."""

from __future__ import annotations

import json
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from uav_mujoco.atomic import atomic_path, write_bytes_atomic
from uav_mujoco.training.run_state import load_rows
from uav_mujoco.training.sweep_config import sweep_from_dict

METRICS = {"success_rate": "success", "collision_rate": "collisions", "spl": "SPL"}
BOOTSTRAP = 10_000
IQM_MIN_SEEDS = 5


def bootstrap_ci(values, level: float = 0.95, resamples: int = BOOTSTRAP, seed: int = 0) -> tuple[float, float]:
    """Percentile bootstrap interval of the mean (a fixed generator: the report is reproducible)."""
    x = np.asarray(values, dtype=float)
    if len(x) < 2:
        return float(x.mean()), float(x.mean())
    means = np.random.default_rng(seed).choice(x, size=(resamples, len(x)), replace=True).mean(axis=1)
    tail = (1.0 - level) / 2.0
    return float(np.quantile(means, tail)), float(np.quantile(means, 1.0 - tail))


def iqm(values) -> float:
    """Interquartile mean: the mean of the middle half of the sorted values (a quarter cut at each end)."""
    x = np.sort(np.asarray(values, dtype=float))
    cut = int(np.floor(len(x) * 0.25))
    return float(x[cut : len(x) - cut].mean())


def load_trials(folder: Path) -> list[dict[str, Any]]:
    """Every trial of the sweep in ``folder``: its key, seed, evaluation rows and whether it finished."""
    sweep = json.loads((folder / "sweep.json").read_text())
    trials = []
    for trial in sweep_from_dict(sweep).trials():
        run = trial.run_dir(folder)
        trials.append(
            {
                "key": (trial.algorithm, trial.preset, trial.override),
                "seed": trial.seed,
                "name": trial.name,
                "rows": load_rows(run / trial.algorithm / "eval.csv"),
                "finished": (run / "summary.json").exists(),
            }
        )
    return trials


def aggregate(trials: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """One entry per key x permutation over the finished trials: final values per seed and their stats."""
    out = []
    finished = [t for t in trials if t["finished"]]
    for key in dict.fromkeys(t["key"] for t in finished):
        group = [t for t in finished if t["key"] == key]
        perms = list(dict.fromkeys(r["permutation"] for t in group for r in t["rows"]))
        for perm in perms:
            entry: dict[str, Any] = {"algorithm": key[0], "preset": key[1], "override": key[2], "permutation": perm}
            finals = [
                [r for r in t["rows"] if r["permutation"] == perm][-1]
                for t in group
                if any(r["permutation"] == perm for r in t["rows"])
            ]
            entry["seeds"] = len(finals)
            for metric in METRICS:
                values = [float(r[metric]) for r in finals]
                lo, hi = bootstrap_ci(values)
                entry[metric] = {"values": values, "mean": float(np.mean(values)), "ci95": [lo, hi]}
                if len(values) >= IQM_MIN_SEEDS:
                    entry[metric]["iqm"] = iqm(values)
            out.append(entry)
    return out


def markdown(entries: list[dict[str, Any]], n_trials: int, n_finished: int) -> str:
    lines = [
        f"{n_finished} of {n_trials} trials finished. Final evaluation of each stage; mean over seeds "
        f"[95 % bootstrap CI]{'; IQM from 5 seeds on' if any('iqm' in e['success_rate'] for e in entries) else ''}.",
        "",
        "| algorithm | preset | override | permutation | seeds | success | collisions | SPL |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for e in entries:
        cells = []
        for metric in METRICS:
            m = e[metric]
            text = f"{m['mean']:.2f} [{m['ci95'][0]:.2f}, {m['ci95'][1]:.2f}]"
            cells.append(text + (f" (IQM {m['iqm']:.2f})" if "iqm" in m else ""))
        lines.append(
            f"| {e['algorithm']} | {e['preset']} | {e['override']} | {e['permutation']} | {e['seeds']} | "
            + " | ".join(cells)
            + " |"
        )
    return "\n".join(lines) + "\n"


def curve(rows: list[dict[str, str]], metric: str, grid: np.ndarray) -> np.ndarray:
    """A trial's metric on ``grid`` (total steps): the latest evaluation at or before each point, NaN
    before its first evaluation and after its last."""
    steps = np.array([int(r["timesteps"]) for r in rows])
    values = np.array([float(r[metric]) for r in rows])
    index = np.searchsorted(steps, grid, side="right") - 1
    out = np.where(index >= 0, values[np.clip(index, 0, None)], np.nan)
    out[grid > steps[-1]] = np.nan
    return out


def plot_curves(trials: list[dict[str, Any]], folder: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    written: list[Path] = []
    done = [t for t in trials if t["rows"]]
    if not done:
        return written
    end = max(int(r["timesteps"]) for t in done for r in t["rows"])
    grid = np.linspace(0, end, 200)
    for metric, label in METRICS.items():
        fig, ax = plt.subplots(figsize=(7.2, 4.2), dpi=100)
        for key in dict.fromkeys(t["key"] for t in done):
            stack = np.array([curve(t["rows"], metric, grid) for t in done if t["key"] == key])
            seen = (~np.isnan(stack)).sum(axis=0)
            with warnings.catch_warnings():  # columns no seed has reached are NaN, as they should be
                warnings.simplefilter("ignore", RuntimeWarning)
                mean = np.nanmean(stack, axis=0)
            lo, hi = np.full_like(grid, np.nan), np.full_like(grid, np.nan)
            for i in np.flatnonzero(seen >= 2):
                lo[i], hi[i] = bootstrap_ci(stack[~np.isnan(stack[:, i]), i], resamples=1000)
            line = ax.plot(grid, mean, label=f"{' / '.join(key)} ({len(stack)} seeds)")[0]
            ax.fill_between(grid, lo, hi, color=line.get_color(), alpha=0.2, linewidth=0)
        ax.set_ylim(-0.02, 1.02)
        ax.set_xlabel("environment steps (each seed's latest evaluation)")
        ax.set_ylabel(f"{label} on held-out episodes")
        ax.set_title(f"Sweep: {label}, mean over seeds with 95 % bootstrap interval")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="best")
        fig.tight_layout()
        path = folder / f"curves_{metric}.png"
        with atomic_path(path) as tmp:
            fig.savefig(tmp, format="png")
        plt.close(fig)
        written.append(path)
    return written


def write_report(folder: str | Path) -> Path:
    """report.md, report.json and curves_<metric>.png in the sweep folder; returns report.md's path."""
    folder = Path(folder)
    trials = load_trials(folder)
    entries = aggregate(trials)
    finished = sum(t["finished"] for t in trials)
    unfinished = [t["name"] for t in trials if not t["finished"]]
    write_bytes_atomic(
        folder / "report.json",
        json.dumps(
            {"trials": len(trials), "finished": finished, "unfinished": unfinished, "entries": entries}, indent=2
        ).encode(),
    )
    text = markdown(entries, len(trials), finished)
    if unfinished:
        text += f"\nUnfinished: {', '.join(unfinished)}.\n"
    path = folder / "report.md"
    write_bytes_atomic(path, text.encode())
    plot_curves(trials, folder)
    return path
