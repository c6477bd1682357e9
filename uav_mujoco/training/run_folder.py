"""Run folders: a new one made exclusively, what marks a recipe run, and whether a run has finished."""

from __future__ import annotations

import datetime as dt
import json
from pathlib import Path
from typing import Any

from uav_mujoco.training.run_state import RunFolderError

RECIPE_FILE = "recipe.toml"
"""What marks a recipe run folder: the recipe's text as the run started it."""


def is_recipe_run(run_dir: Path) -> bool:
    return (Path(run_dir) / RECIPE_FILE).exists()


def new_run_dir(requested: Path | None, root: Path = Path("runs")) -> Path:
    """Create the run folder exclusively: ``root``/<time>[-<n>] by default; a given folder must be new or
    empty (RunFolderError otherwise, saying how to continue it)."""
    if requested is not None:
        try:
            requested.mkdir(parents=True, exist_ok=False)
        except FileExistsError:
            if any(requested.iterdir()):
                raise RunFolderError(
                    f"--run-dir {requested} exists and is not empty: continue it with --resume {requested} "
                    f"or choose a new folder"
                ) from None
        return requested
    base = root / dt.datetime.now().strftime("%Y%m%d-%H%M%S")
    base.parent.mkdir(parents=True, exist_ok=True)
    for n in range(1000):
        candidate = base if n == 0 else base.with_name(f"{base.name}-{n}")
        try:
            candidate.mkdir()  # atomic: two trainers never get the same folder
            return candidate
        except FileExistsError:
            continue
    raise RunFolderError(f"could not create a new run folder beside {base}")


def run_is_complete(config: Any, run_dir: Path) -> bool:
    """Whether every stage of every algorithm of ``config`` (a RunConfig) has finished in ``run_dir``."""
    for algorithm in config.algorithms:
        state = run_dir / algorithm / "state.json"
        if not state.exists():
            return False
        try:
            done = set(json.loads(state.read_text()).get("done", []))
        except json.JSONDecodeError:
            return False
        if not set(range(config.start_stage - 1, len(config.stages))) <= done:
            return False
    return True
