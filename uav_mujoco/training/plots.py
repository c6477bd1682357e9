"""Training curves in the manner of the paper's Figs. 2-10: one metric per figure, one line per permutation."""

from __future__ import annotations

from pathlib import Path

from uav_mujoco.atomic import atomic_path

METRICS = {
    "success_rate": "Success rate",
    "collision_rate": "Collision rate",
    "mean_path_length": "Mean path length (m)",
    "spl": "SPL",
}


def plot_curves(rows: list[dict], out_dir: str | Path, algorithm: str) -> list[Path]:
    """PNG per metric under ``out_dir``; ``rows`` are evaluation rows of one algorithm."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir = Path(out_dir)
    written = []
    spans = stage_spans(rows)
    stages = list(spans)
    for metric, label in METRICS.items():
        fig, ax = plt.subplots(figsize=(6.4, 4.0), dpi=100)
        for perm in stages:
            points = [(int(r["timesteps"]), float(r[metric])) for r in rows if r["permutation"] == perm]
            if points:
                xs, ys = zip(*points)
                ax.plot(xs, ys, marker="o", markersize=3, label=perm)
        if metric != "mean_path_length":
            ax.set_ylim(-0.02, 1.02)  # rates on a fixed axis: a flat failure must not look like noise
        for perm in stages[1:]:  # stage boundaries
            ax.axvline(spans[perm][0], color="0.6", linewidth=0.8, linestyle="--")
        ax.set_xlabel("environment steps (dashed: a new stage begins)")
        ax.set_ylabel(label)
        ax.set_title(f"{algorithm.upper()}: {label.lower()} during training")
        written.append(_finish(fig, ax, out_dir / f"{algorithm}_{metric}.png", legend=bool(stages)))
    return written


def _finish(fig, ax, path: Path, legend: bool = True) -> Path:
    """Grid, legend and layout; the PNG written atomically; the figure closed."""
    import matplotlib.pyplot as plt

    ax.grid(alpha=0.3)
    if legend:
        ax.legend(fontsize=8, loc="best")
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png")
    plt.close(fig)
    return path


ALGORITHM_COLOURS = {"ppo": "tab:blue", "dqn": "tab:orange", "ddpg": "tab:green"}
REFERENCE_STYLES = {"greedy": ("0.45", ":"), "astar": ("0.1", "--")}
"""Baseline -> (colour, line style) of its reference level."""


def stage_spans(rows: list[dict]) -> dict[str, tuple[int, int]]:
    """Permutation -> (first, last) environment step of its stage in one algorithm's rows."""
    spans: dict[str, tuple[int, int]] = {}
    for r in rows:
        start, end = int(r["timesteps"]) - int(r["stage_timesteps"]), int(r["timesteps"])
        lo, hi = spans.get(r["permutation"], (start, end))
        spans[r["permutation"]] = (min(lo, start), max(hi, end))
    return spans


def plot_run(
    results: dict[str, list[dict]], out_dir: str | Path, references: dict | None = None, title: str = ""
) -> list[Path]:
    """One PNG per metric with every algorithm of a run (``run_<metric>.png``): rates on a fixed 0-1 axis,
    stage boundaries marked in each algorithm's colour with the permutation named, and where
    ``references`` ({permutation: {baseline: {metric: value}}}) are given, the baselines' levels over the
    stage's steps."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir = Path(out_dir)
    written = []
    spans = stage_spans([r for rows in results.values() for r in rows])  # each stage over all algorithms
    for metric, label in METRICS.items():
        fig, ax = plt.subplots(figsize=(7.2, 4.2), dpi=100)
        for algorithm, rows in results.items():
            colour = ALGORITHM_COLOURS.get(algorithm)
            xs = [int(r["timesteps"]) for r in rows]
            ax.plot(
                xs, [float(r[metric]) for r in rows], marker="o", markersize=3, color=colour, label=algorithm.upper()
            )
            for perm, (lo, _) in list(stage_spans(rows).items())[1:]:
                ax.axvline(lo, color=colour, linewidth=0.8, linestyle="--", alpha=0.6)
        for baseline, (colour, style) in REFERENCE_STYLES.items():
            labelled = False
            for perm, levels in (references or {}).items():
                if perm in spans and baseline in levels and metric in levels[baseline]:
                    lo, hi = spans[perm]
                    ax.hlines(
                        float(levels[baseline][metric]),
                        lo,
                        hi,
                        colors=colour,
                        linestyles=style,  # type: ignore[arg-type]
                        linewidth=1.2,
                        label="_nolegend_" if labelled else f"{baseline} (same episodes)",
                    )
                    labelled = True
        if metric != "mean_path_length":
            ax.set_ylim(-0.02, 1.08)
        top = ax.get_ylim()[1]
        for perm, (lo, hi) in spans.items():
            ax.text((lo + hi) / 2, top, perm, ha="center", va="bottom", fontsize=8, color="0.3")
        ax.set_xlabel("environment steps (dashed verticals: a new stage begins)")
        ax.set_ylabel(label)
        ax.set_title(f"{label} on held-out episodes{(' - ' + title) if title else ''}", pad=14)
        written.append(_finish(fig, ax, out_dir / f"run_{metric}.png"))
    return written
