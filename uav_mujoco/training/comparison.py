"""The closing table of a curriculum run: its final models beside the committed policies and the
baselines, on the same evaluation episodes of the run's last stage."""

from __future__ import annotations

import json
from pathlib import Path

from uav_mujoco.agents.evaluation import EVAL_SEED_BASE, evaluate
from uav_mujoco.agents.pretrained import COMMITTED, POLICIES_DIR, load_policy
from uav_mujoco.atomic import write_bytes_atomic
from uav_mujoco.training.curriculum import reference_levels
from uav_mujoco.training.run_config import RunConfig

COLUMNS = ("success_rate", "static_collision_rate", "dynamic_collision_rate", "timeout_rate", "spl")
HEADS = ("policy", "success", "static", "dynamic", "timeouts", "SPL")


def comparison_rows(config: RunConfig, run_dir: Path, results: dict[str, list[dict]]) -> list[dict]:
    """Rows for the last stage's permutation: this run's final evaluation of each algorithm, each committed
    policy and the run's baselines (``RUN/baselines.json``), all on episodes ``EVAL_SEED_BASE + i``."""
    k, permutation = len(config.stages), config.stages[-1]
    rows = []
    for algorithm, run_rows in results.items():
        last = [r for r in run_rows if int(r["stage"]) == k]
        if last:
            rows.append({"policy": f"this run: {algorithm}", **{c: float(last[-1][c]) for c in COLUMNS}})
    for name in COMMITTED:
        if not (POLICIES_DIR / name / "policy.json").exists():  # an install without the repository's results/
            continue
        policy = load_policy(name)  # a record that no longer loads is an error, not a missing row
        env = policy.make_env(permutation)
        result = evaluate(policy.predict, env, config.eval_episodes, EVAL_SEED_BASE).as_dict()
        env.close()
        rows.append({"policy": f"committed: {name}", **{c: result[c] for c in COLUMNS}})
    for name, result in reference_levels(config, run_dir).get(permutation, {}).items():
        rows.append({"policy": f"baseline: {name}", **{c: result[c] for c in COLUMNS}})
    return rows


def comparison_table(config: RunConfig, run_dir: str | Path, results: dict[str, list[dict]]) -> str:
    """The table as text (also written to ``RUN/comparison.json``)."""
    run_dir = Path(run_dir)
    rows = comparison_rows(config, run_dir, results)
    write_bytes_atomic(run_dir / "comparison.json", json.dumps(rows, indent=2).encode())
    lines = [HEADS] + [(r["policy"], *(f"{r[c]:.2f}" for c in COLUMNS)) for r in rows]
    widths = [max(len(line[i]) for line in lines) for i in range(len(HEADS))]
    text = "\n".join("  ".join(cell.ljust(w) for cell, w in zip(line, widths)).rstrip() for line in lines)
    return (
        f"\n{config.stages[-1]}, the same {config.eval_episodes} evaluation episodes for every row "
        f"(seeds {EVAL_SEED_BASE:,} + i):\n{text}"
    )
