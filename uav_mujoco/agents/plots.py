"""Training curves in the manner of the paper's Figs. 2-10: one metric per figure, one line per permutation."""
from __future__ import annotations

from pathlib import Path

from ..atomic import atomic_path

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
    stages = list(dict.fromkeys(r["permutation"] for r in rows))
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
            first = min(int(r["timesteps"]) - int(r["stage_timesteps"]) for r in rows if r["permutation"] == perm)
            ax.axvline(first, color="0.6", linewidth=0.8, linestyle="--")
        ax.set_xlabel("environment steps (dashed: a new stage begins)")
        ax.set_ylabel(label)
        ax.set_title(f"{algorithm.upper()}: {label.lower()} during training")
        ax.grid(alpha=0.3)
        if stages:
            ax.legend(fontsize=8)
        fig.tight_layout()
        path = out_dir / f"{algorithm}_{metric}.png"
        with atomic_path(path) as tmp:
            fig.savefig(tmp, format="png")
        plt.close(fig)
        written.append(path)
    return written
