"""Run a recipe (``recipe.py``) from scratch into one folder, resumably, and export its policy.

Layout of a recipe run folder::

    RUN/recipe.toml               the recipe's text as run (a resume refuses another one)
    RUN/recipe.json               its name, path, hash and smoke-test cap, and the starting policy's record
                                  (``start_from``) as it was when the run began
    RUN/phase<k>_<name>/          each phase's curriculum run folder (``curriculum`` layout)
    RUN/policy/                   the last phase's final model as a policy folder, with policy.json

``policy.json`` is the run's record: the recipe (path and sha256), the git commit, the package versions,
the seed, the torch threads, total env steps and wall time, per phase its stages, steps, wall time and
closing evaluation, and the resolved preset of the last phase (what ``load_policy`` rebuilds the env
from). It holds no machine path.
"""

from __future__ import annotations

import json
from pathlib import Path

from uav_mujoco.agents.loading import export_policy
from uav_mujoco.agents.pretrained import POLICIES_DIR
from uav_mujoco.atomic import write_bytes_atomic
from uav_mujoco.training.curriculum import run_curriculum
from uav_mujoco.training.provenance import cpu_model, git_state, package_versions
from uav_mujoco.training.recipe import Recipe
from uav_mujoco.training.run_config import RunConfig
from uav_mujoco.training.run_folder import RECIPE_FILE
from uav_mujoco.training.run_state import RunFolderError, load_rows

POLICY_FOLDER = "policy"


def phase_dir(run_dir: Path, recipe: Recipe, k: int) -> Path:
    return run_dir / f"phase{k + 1}_{recipe.phases[k].name}"


def final_model(run_dir: Path, recipe: Recipe, k: int) -> Path:
    """The final model of phase ``k``'s last stage."""
    stages = recipe.phases[k].stages
    return phase_dir(run_dir, recipe, k) / recipe.algorithm / f"stage{len(stages)}_{stages[-1]}" / "final_model.zip"


def run_recipe(recipe: Recipe, text: str, run_dir: str | Path, source: str, progress_bar: bool = True) -> Path:
    """Train every phase of ``recipe`` (whose file's text is ``text``, found at ``source``) in ``run_dir``,
    continuing whatever the folder already holds; returns the exported policy folder."""
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    stored = run_dir / RECIPE_FILE
    if stored.exists() and stored.read_text() != text:
        raise RunFolderError(
            f"{run_dir} was started from another recipe (its {RECIPE_FILE} differs from {source}): "
            f"resume it with --resume {run_dir} alone, or start a new run folder"
        )
    if not stored.exists():
        record: dict[str, object] = {
            "name": recipe.name,
            "path": source,
            "sha256": recipe.sha256,
            "cap_steps": recipe.cap_steps,
        }
        if recipe.start_from:  # read now: the starting policy's folder may change before the export
            record["start_from"] = _start_record(recipe.start_from)
        write_bytes_atomic(run_dir / "recipe.json", json.dumps(record, indent=2).encode())
        write_bytes_atomic(stored, text.encode())
    init_from = str(POLICIES_DIR / recipe.start_from) if recipe.start_from else None
    for k, phase in enumerate(recipe.phases):
        config = recipe.run_config(k, init_from)
        folder = phase_dir(run_dir, recipe, k)
        written = folder / "config.json"
        if written.exists() and RunConfig.from_json(written.read_text(), written) != config:
            raise RunFolderError(f"{written} is not phase {phase.name!r} of this recipe: start a new run folder")
        command = f"python training/run_curriculum.py --recipe {source}  # phase {k + 1}/{len(recipe.phases)}"
        run_curriculum(config, folder, command=command, progress_bar=progress_bar)
        init_from = str(final_model(run_dir, recipe, k))
    last = len(recipe.phases) - 1
    return export_policy(
        final_model(run_dir, recipe, last), run_dir / POLICY_FOLDER, policy_record(recipe, run_dir, source)
    )


def policy_record(recipe: Recipe, run_dir: Path, source: str) -> dict:
    """policy.json of a finished recipe run (module doc)."""
    phases, steps, wall = [], 0, 0.0
    for k, phase in enumerate(recipe.phases):
        folder = phase_dir(run_dir, recipe, k) / recipe.algorithm
        rows = load_rows(folder / "eval.csv")
        state = json.loads((folder / "state.json").read_text())
        final = rows[-1]
        steps = int(final["timesteps"])
        wall += float(state["wall_time"])
        phases.append(
            {
                "name": phase.name,
                "stages": list(phase.stages),
                "timesteps": steps,
                "wall_time_s": round(float(state["wall_time"]), 1),
                "final_evaluation": {
                    key: float(final[key]) for key in ("episodes", "success_rate", "collision_rate", "spl")
                },
            }
        )
    preset = recipe.preset(len(recipe.phases) - 1)
    return {
        "name": recipe.name,
        "algorithm": recipe.algorithm,
        "preset_file": recipe.preset_file,
        "recipe": source,
        "recipe_sha256": recipe.sha256,
        "cap_steps": recipe.cap_steps,
        "trained_by": f"python training/run_curriculum.py --recipe {source}",
        **({"start_from": _started_from(recipe.start_from, run_dir)} if recipe.start_from else {}),
        **git_state(),
        "packages": package_versions(),
        "cpu": cpu_model(),
        "seed": recipe.seed,
        "torch_threads": recipe.torch_threads,
        "timesteps": steps,
        "wall_time_s": round(wall, 1),
        "phases": phases,
        "preset": preset.to_dict(),
    }


def _started_from(name: str, run_dir: Path) -> dict:
    """The starting policy's record as the run read it when it began (its recipe.json), or as it is now for a
    run folder from before recipe.json held it."""
    stored = json.loads((run_dir / "recipe.json").read_text()).get("start_from")
    return stored if stored else _start_record(name)


def _start_record(name: str) -> dict:
    """What a recipe's starting policy was: its name and what its own policy.json says made it."""
    meta = json.loads((POLICIES_DIR / name / "policy.json").read_text())
    return {"policy": name, **{k: meta[k] for k in ("recipe", "recipe_sha256", "git_commit") if k in meta}}
