"""Recipes, the seed protocol, the main job's defaults and policies that load with their env."""

from __future__ import annotations

import csv
import hashlib
import json
import subprocess
import sys
from dataclasses import asdict, replace
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from uav_mujoco.agents import seeds  # noqa: E402
from uav_mujoco.agents.pretrained import NAMED_ALGORITHMS  # noqa: E402
from uav_mujoco.errors import ConfigError  # noqa: E402
from uav_mujoco.training import recipe as recipe_module  # noqa: E402
from uav_mujoco.training.recipe import load_recipe, parse_recipe  # noqa: E402
from uav_mujoco.training.run_config import RunConfig  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "training" / "run_curriculum.py"
RECIPES = ROOT / "training" / "recipes"
COMMITTED = ("ppo", "dqn", "ddpg")
EXTRA = ("ddpg_snap", "dqn_rehearsal", "ppo_rehearsal")

MINIMAL = """
algorithm = "dqn"
[[phase]]
name = "curriculum"
stages = ["perm1"]
steps_per_stage = 100
"""


def _cli(*args: str, cwd: Path, timeout: float = 900) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, str(SCRIPT), *args], cwd=cwd, capture_output=True, text=True, timeout=timeout
    )


def _strings(value) -> list[str]:
    if isinstance(value, dict):
        return [s for v in value.values() for s in _strings(v)]
    if isinstance(value, list):
        return [s for v in value for s in _strings(v)]
    return [value] if isinstance(value, str) else []


def test_every_committed_recipe_loads_with_all_its_phases_checked():
    for name in (*COMMITTED, *EXTRA):
        recipe, algorithm = load_recipe(RECIPES / f"{name}.toml"), NAMED_ALGORITHMS[name]
        assert recipe.algorithm == algorithm and recipe.torch_threads == 1 and recipe.seed == 0
        configs = [recipe.run_config(k) for k in range(len(recipe.phases))]
        assert all(c.algorithms == (algorithm,) and c.torch_threads == 1 for c in configs)
        # every recipe starts with the curriculum from new weights, or from a policy whose recipe does
        start = load_recipe(RECIPES / f"{recipe.start_from}.toml") if recipe.start_from else recipe
        assert start.start_from is None and start.run_config(0).stages[0] == "perm1"
    assert load_recipe(RECIPES / "ddpg.toml").preset(0).action_mode == "continuous"  # the paper's DDPG action
    for name in COMMITTED:  # the paper's own configuration, for the rows that compare
        paper = load_recipe(RECIPES / f"{name}_paper.toml")
        preset = paper.preset(0)
        assert paper.preset_file == "paper" and preset.map_channels == ("occupancy",) and preset.reward_scales == {}
        assert preset.action_mode == ("continuous" if name == "ddpg" else "discrete")
    rehearsal = load_recipe(RECIPES / "dqn_rehearsal.toml")
    last = rehearsal.preset(len(rehearsal.phases) - 1)
    assert last.reward_scales == {"step": -0.2} and last.hyperparameters.exploration_final_eps == 0.05
    assert rehearsal.preset(0).reward_scales == {} and rehearsal.preset(0).map_channels == ("occupancy", "visited")
    dqn = load_recipe(RECIPES / "dqn.toml")  # the rehearsal policy continued with its last phase's settings
    assert dqn.start_from == "dqn_rehearsal" and dqn.preset(0).hyperparameters.mask_margin == 0.2
    assert dqn.preset(0).reward_scales == last.reward_scales and dqn.preset(0).map_channels == last.map_channels
    # its second phase only adds the movers a step before to the map
    assert dqn.preset(1).map_channels == (*last.map_channels, "movers_previous")
    assert dqn.preset(1).hyperparameters == dqn.preset(0).hyperparameters
    ppo = load_recipe(RECIPES / "ppo.toml")  # the rehearsal PPO continued with a revisit cost beside its living cost
    assert ppo.start_from == "ppo_rehearsal"
    assert ppo.preset(0).reward_scales == {"time": -0.02, "revisit": -0.3}
    assert len(ppo.phases) == 5 and ppo.preset(1) == ppo.preset(0)  # two phases of the same settings
    third = ppo.preset(2)  # then one that only adds the proximity cost
    assert third.reward_scales == {**ppo.preset(0).reward_scales, "proximity": -0.05}
    assert third.hyperparameters == ppo.preset(0).hyperparameters and third.map_channels == ppo.preset(0).map_channels
    fourth = ppo.preset(3)  # then one that adds the movement cost and the idle cost at its scale
    assert fourth.reward_scales == {**third.reward_scales, "step": -0.1, "idle": -0.1}
    assert fourth.hyperparameters == third.hyperparameters and fourth.map_channels == third.map_channels
    fifth = ppo.preset(4)  # then the same two costs doubled
    assert fifth.reward_scales == {**third.reward_scales, "step": -0.2, "idle": -0.2}
    assert fifth.hyperparameters == third.hyperparameters and fifth.map_channels == third.map_channels
    ddpg = load_recipe(RECIPES / "ddpg.toml")  # velocity commands, then the shield target, then prioritised replay
    shield, replay = ddpg.preset(1).hyperparameters, ddpg.preset(2).hyperparameters
    assert len(ddpg.phases) == 3 and shield.shield_target == 100 and shield.prioritised_replay == 0
    assert replay == replace(shield, prioritised_replay=0.6, prioritised_replay_beta=0.4)
    assert ddpg.preset(2).reward_scales == ddpg.preset(1).reward_scales


@pytest.mark.parametrize(
    "text, message",
    [
        ("learning_rate = 1\n" + MINIMAL, "recipe 'r' key 'learning_rate' is invalid: valid keys are algorithm"),
        (MINIMAL.replace('algorithm = "dqn"', 'algorithm = "sac"'), "algorithm='sac' is invalid: must be one of"),
        (
            MINIMAL.replace('"perm1"', '"perm9"'),
            "recipe 'r' phase 'curriculum': stage='perm9' is invalid: must be one of perm1",
        ),
        (MINIMAL + "stepz = 3\n", "recipe 'r' phase 1 key 'stepz' is invalid: valid keys are name, stages"),
        (MINIMAL.replace("steps_per_stage = 100", ""), "recipe 'r' phase 1 needs 'steps_per_stage'"),
        (MINIMAL + "[phase.overrides]\nlearning_rat = 1\n", "key 'learning_rat' is invalid: valid keys are"),
        (
            MINIMAL + "[phase.overrides]\nhyperparameters = { gama = 0.9 }\n",
            "overrides hyperparameters key 'gama' is invalid",
        ),
        ('algorithm = "ppo"\n', "recipe 'r' has no [[phase]]: give at least one"),
        (MINIMAL + MINIMAL.split("\n", 2)[2], "phase name 'curriculum' is used twice"),
        (MINIMAL.replace('algorithm = "dqn"', 'algorithm = "dqn"\nseed = 5000000'), "seed=5000000 is invalid"),
        (MINIMAL.replace('algorithm = "dqn"', 'algorithm = "dqn"\ntorch_threads = 0'), "torch_threads=0 is invalid"),
        ("algorithm = [", "recipe 'r' is not valid TOML"),
        (MINIMAL + "uavs = 0\n", "recipe 'r' phase 'curriculum': uavs=0 is invalid: must be an integer from 1 to 64"),
        (
            MINIMAL.replace('"perm1"', '"perm2+perm6"') + "uavs = 4\n",
            "stage='perm2+perm6' is invalid with uavs=4: a multi-UAV stage flies one permutation",
        ),
        (
            MINIMAL.replace('algorithm = "dqn"', 'algorithm = "dqn"\nstart_from = "ppo"'),
            "start_from='ppo' is invalid: a dqn recipe starts from a committed dqn policy "
            "('dqn', 'dqn_rehearsal', 'multi')",
        ),
    ],
)
def test_bad_recipes_are_refused_naming_the_key_before_anything_trains(text, message):
    with pytest.raises(ConfigError) as error:
        parse_recipe(text, "r")
    assert message in str(error.value)


def test_cli_recipe_errors_are_one_line_before_training(tmp_path):
    missing = _cli("--recipe", str(RECIPES / "sac.toml"), cwd=tmp_path)
    assert (
        missing.returncode == 2
        and "no such file; recipes in" in missing.stderr
        and "ddpg, ddpg_paper, ddpg_snap, dqn" in missing.stderr
    )
    mixed = _cli("--recipe", str(RECIPES / "dqn.toml"), "--algo", "dqn", cwd=tmp_path)
    assert mixed.returncode == 2 and "--algo cannot go with a recipe run" in mixed.stderr
    assert "Traceback" not in missing.stderr + mixed.stderr and not (tmp_path / "runs").exists()


def _smoke(name: str, tmp_path: Path, cap: int = 200) -> Path:
    run = tmp_path / name
    done = _cli(
        "--recipe", str(RECIPES / f"{name}.toml"), "--cap-steps", str(cap), "--run-dir", str(run), "--no-progress",
        cwd=tmp_path,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr[-3000:]
    return run


def _check_policy_record(run: Path, name: str) -> dict:
    meta = json.loads((run / "policy" / "policy.json").read_text())
    recipe = load_recipe(RECIPES / f"{name}.toml")
    assert meta["recipe"] == f"training/recipes/{name}.toml" and meta["recipe_sha256"] == recipe.sha256
    assert meta["algorithm"] == NAMED_ALGORITHMS[name] and meta["seed"] == 0 and meta["torch_threads"] == 1
    assert [p["name"] for p in meta["phases"]] == [p.name for p in recipe.phases]
    assert meta["timesteps"] == meta["phases"][-1]["timesteps"] > 0
    assert meta["wall_time_s"] == pytest.approx(sum(p["wall_time_s"] for p in meta["phases"]), abs=0.5)
    assert set(meta["packages"]) >= {"python", "mujoco", "torch", "stable-baselines3"}
    assert not [s for s in _strings(meta) if s.startswith("/") or "tmp" in s.split("/")], "machine paths"
    return meta


def test_a_recipe_runs_end_to_end_shortened_and_its_policy_loads_with_its_env(tmp_path):
    from uav_mujoco.agents.pretrained import load_policy

    run = _smoke("dqn_rehearsal", tmp_path)
    meta = _check_policy_record(run, "dqn_rehearsal")
    assert meta["cap_steps"] == 200 and meta["preset"]["reward_scales"] == {"step": -0.2}
    # each later phase started from the previous phase's final model: steps accumulate
    steps = [p["timesteps"] for p in meta["phases"]]
    assert steps == sorted(steps) and len(set(steps)) == len(steps)
    policy = load_policy(run / "policy")
    env = policy.make_env("perm6")
    assert env.observation_space == policy.model.observation_space
    obs, _ = env.reset(seed=seeds.SPLIT_START["test"])
    obs, *_ = env.step(policy.predict(obs))
    env.close()
    again = _cli("--resume", str(run), "--no-progress", cwd=tmp_path)
    assert again.returncode == 0, again.stderr[-2000:]
    assert "start:" not in again.stdout  # every phase complete: nothing trains again


def test_the_multi_uav_recipe_runs_shortened_from_the_committed_dqn_with_per_uav_evaluations(tmp_path):
    from uav_mujoco.agents.pretrained import load_policy
    from uav_mujoco.training.run_state import load_rows

    run = _smoke("multi", tmp_path, cap=100)
    meta = json.loads((run / "policy" / "policy.json").read_text())
    assert meta["recipe"] == "training/recipes/multi.toml" and meta["algorithm"] == "dqn"
    start = meta["start_from"]
    assert start["policy"] == "dqn" and start["recipe"] == "training/recipes/dqn.toml"
    # read when the run began, so that a starting policy renamed or replaced mid-run does not change it
    assert json.loads((run / "recipe.json").read_text())["start_from"] == start
    committed = json.loads((ROOT / "results" / "policies" / "dqn" / "policy.json").read_text())
    assert meta["timesteps"] > committed["timesteps"]  # it continued the committed model's steps
    assert not [s for s in _strings(meta) if s.startswith("/") or "tmp" in s.split("/")], "machine paths"
    rows = load_rows(run / "phase1_swarm" / "dqn" / "eval.csv")
    assert rows and all(r["uav_collision_rate"] != "" for r in rows)  # per-UAV rows of 4-UAV arenas
    assert all(float(r["episodes"]) == recipe_module.SMOKE_EVAL_EPISODES for r in rows)
    swarm = load_policy(run / "policy").make_swarm("perm6", 4)
    observations, _ = swarm.reset(seed=1)
    assert set(observations) == {"uav_0", "uav_1", "uav_2", "uav_3"}


@pytest.mark.slow
@pytest.mark.parametrize("name", ["ppo", "ppo_rehearsal", "dqn", "ddpg", "ddpg_snap"])
def test_the_other_recipes_run_end_to_end_shortened(tmp_path, name):
    run = _smoke(name, tmp_path)
    _check_policy_record(run, name)


@pytest.mark.slow
def test_an_interrupted_recipe_resumes_to_the_same_policy(tmp_path):
    run = _smoke("dqn_rehearsal", tmp_path)
    first = json.loads((run / "policy" / "policy.json").read_text())
    import shutil

    for folder in ("phase3_rehearsal_step_cost", "phase4_rehearsal_low_epsilon", "policy"):
        shutil.rmtree(run / folder)  # as if killed after phase 2
    resumed = _cli("--resume", str(run), "--no-progress", cwd=tmp_path)
    assert resumed.returncode == 0, resumed.stderr[-2000:]
    second = json.loads((run / "policy" / "policy.json").read_text())
    assert [p["final_evaluation"] for p in second["phases"]] == [p["final_evaluation"] for p in first["phases"]]
    assert second["timesteps"] == first["timesteps"]


# -- the seed protocol ------------------------------------------------------------------------------
def test_the_seed_ranges_are_disjoint_and_every_named_start_lies_in_its_own():
    spans = [seeds.TRAINING, seeds.VALIDATION, seeds.TEST]
    for a, b in zip(spans, spans[1:]):
        assert a.stop <= b.start
    assert seeds.split_of(seeds.TRAINER_EVAL_START) == "validation"
    assert {name: seeds.split_of(start) for name, start in seeds.SPLIT_START.items()} == {
        "validation": "validation",
        "test": "test",
    }
    # the largest derived training seed of an allowed run stays in the training range
    largest = seeds.MAX_RUN_SEED - 1 + 99 * seeds.STAGE_SEED_STRIDE + 15 * seeds.ENV_SEED_STRIDE
    assert seeds.split_of(largest) == "training"
    with pytest.raises(ConfigError, match="seed=50000000 is invalid: a run's seed must be an integer in"):
        RunConfig(seed=50_000_000)
    with pytest.raises(ConfigError, match="split='train' is invalid: must be one of validation, test"):
        seeds.split_start("train")


def test_evaluate_split_selects_the_documented_seeds(tmp_path):
    script = ROOT / "training" / "evaluate.py"
    out = tmp_path / "e"
    args = ["--baselines", "greedy", "--permutations", "perm1", "--episodes", "2", "--out", str(out)]
    done = subprocess.run([sys.executable, str(script), *args, "--split", "test"], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    meta = json.loads(out.with_suffix(".json").read_text())["meta"]
    assert (meta["split"], meta["seed_start"]) == ("test", 50_000_000)
    row = next(csv.DictReader(out.with_suffix(".csv").open()))
    assert float(row["success_ci95_low"]) <= float(row["success_rate"]) <= float(row["success_ci95_high"])
    both = subprocess.run(
        [sys.executable, str(script), *args, "--split", "test", "--seed-start", "7"], capture_output=True, text=True
    )
    assert both.returncode == 2 and "--split and --seed-start both choose the episode seeds" in both.stderr


def test_wilson_interval_matches_hand_computed_values():
    from uav_mujoco.agents.evaluation import wilson_interval

    low, high = wilson_interval(81, 100)
    assert (low, high) == pytest.approx((0.7222, 0.8749), abs=1e-4)
    assert wilson_interval(0, 10)[0] == 0.0 and wilson_interval(10, 10)[1] == 1.0


# -- the main job's defaults ------------------------------------------------------------------------
def _script():
    sys.path.insert(0, str(SCRIPT.parent))
    try:
        import run_curriculum
    finally:
        sys.path.pop(0)
    return run_curriculum


def test_the_main_job_is_argparses_defaults_and_a_seed_changes_only_the_seed():
    script = _script()
    p = script.parser()
    main = script.build_config(p.parse_args([]), p)
    assert main.algorithms == ("ppo", "dqn", "ddpg") and main.stages == ("perm1", "perm2")
    assert [main.budget(a) for a in main.algorithms] == [60_000, 12_000, 12_000]
    assert main.advance_threshold == 0.9 and main.torch_threads == 1
    for algorithm in main.algorithms:
        preset = main.preset(algorithm)
        assert preset.preset_file == "tuned" and preset.map_channels == ("occupancy", "visited")
    seeded = script.build_config(p.parse_args(["--seed", "1"]), p)
    differ = {k for k, v in asdict(main).items() if asdict(seeded)[k] != v}
    assert differ == {"seed"}
    # what marks a recipe run is declared once (uav_mujoco.training.run_folder), the CLI reads it from there
    sources = [*ROOT.joinpath("uav_mujoco").rglob("*.py"), *ROOT.joinpath("training").glob("*.py")]
    assert [p.name for p in sources if "RECIPE_FILE = " in p.read_text()] == ["run_folder.py"]
    help_text = " ".join(p.format_help().split())
    assert "(default: perm1,perm2)" in help_text and "(default: ppo=60000,dqn=12000,ddpg=12000)" in help_text


@pytest.mark.parametrize(
    "args, message",
    [
        (["--steps-per-stage", "sac=5"], "'sac' is not one of ppo, dqn, ddpg"),
        (["--steps-per-stage", "0"], "--steps-per-stage='0' is invalid: give an integer >= 1"),
        (["--cap-steps", "10"], "--cap-steps goes with --recipe only"),
        (["--seed", "-1"], "seed=-1 is invalid"),
    ],
)
def test_bad_main_job_flags_are_one_line_errors(tmp_path, args, message):
    done = _cli(*args, cwd=tmp_path, timeout=120)
    assert done.returncode == 2 and message in done.stderr and "Traceback" not in done.stderr


@pytest.mark.slow
def test_same_seed_and_default_threads_give_the_same_eval_csv_beside_a_busy_process(tmp_path):
    args = ["--algo", "dqn", "--stages", "perm1", "--steps-per-stage", "1500", "--eval-freq", "500"]
    args += ["--eval-episodes", "5", "--no-video", "--no-progress", "--no-compare"]
    quiet = _cli(*args, "--run-dir", str(tmp_path / "a"), cwd=tmp_path)
    busy = subprocess.Popen([sys.executable, "-c", "while True: pass"])
    try:
        loaded = _cli(*args, "--run-dir", str(tmp_path / "b"), cwd=tmp_path)
    finally:
        busy.kill()
    assert quiet.returncode == 0 and loaded.returncode == 0, loaded.stderr[-2000:]

    def rows(run: str) -> list[dict]:
        with (tmp_path / run / "dqn" / "eval.csv").open() as f:
            return [{k: v for k, v in r.items() if k != "wall_time"} for r in csv.DictReader(f)]

    assert len(rows("a")) == 3 and rows("a") == rows("b")
    assert json.loads((tmp_path / "a" / "config.json").read_text())["torch_threads"] == 1


# -- policies that load with their env --------------------------------------------------------------
@pytest.mark.parametrize("name", (*COMMITTED, *EXTRA))
def test_each_committed_policy_loads_by_name_and_flies_its_own_env(name):
    import uav_mujoco

    policy = uav_mujoco.load_policy(name)
    assert policy.algorithm == NAMED_ALGORITHMS[name]
    env = policy.make_env("perm6")
    assert env.observation_space == policy.model.observation_space
    obs, _ = env.reset(seed=seeds.SPLIT_START["validation"])
    action = policy.predict(obs)
    assert env.action_space.contains(np.asarray(action, dtype=env.action_space.dtype))
    batch = {k: np.stack([v, v]) for k, v in obs.items()}
    # a batch gives the same deterministic action (up to float rounding of batched matrix products)
    assert np.allclose(policy.predict(batch)[0], action, atol=1e-5)
    env.step(action)
    env.close()
    longer = policy.make_env("perm2", max_episode_steps=7)
    assert longer.unwrapped.config.max_episode_steps == 7
    longer.close()


def test_load_policy_errors_list_what_is_valid(tmp_path):
    from uav_mujoco.agents.pretrained import load_policy

    with pytest.raises(ConfigError, match="policy='sac' is invalid: no such policy or file; give one of ppo, dqn"):
        load_policy("sac")
    (tmp_path / "empty").mkdir()
    with pytest.raises(ConfigError, match="the folder has no policy.json"):
        load_policy(tmp_path / "empty")
    with pytest.raises(ValueError, match=r"make_env\(reward=...\) is invalid: a policy flies the reward it was"):
        load_policy("dqn").make_env("perm2", reward="ppo")


def test_committed_policy_records_name_their_recipe_and_hold_no_machine_path():
    for name in (*COMMITTED, *EXTRA, "multi"):
        meta = json.loads((ROOT / "results" / "policies" / name / "policy.json").read_text())
        assert meta["recipe"] == f"training/recipes/{name}.toml"
        assert not [s for s in _strings(meta) if s.startswith("/") or "/tmp/" in s], name


NOT_MADE_AT_THEIR_COMMIT = {"ddpg", "ddpg_snap", "dqn_rehearsal", "ppo_rehearsal"}
"""Committed policies whose policy.json does not hold the recipe as it was at its recorded commit (a recipe
file absent at that commit, its hash rewritten later, or a recipe edited before its commit: git_dirty): each is
to be re-made by its recipe (docs/policies.md). A policy re-made leaves this set, which the test keeps exact."""


def test_each_committed_policy_records_its_recipe_as_it_was_at_its_commit():
    def git(*args: str) -> subprocess.CompletedProcess:
        return subprocess.run(["git", "-C", str(ROOT), *args], capture_output=True, timeout=60)

    mismatched = set()
    for name in (*COMMITTED, *EXTRA, "multi"):
        meta = json.loads((ROOT / "results" / "policies" / name / "policy.json").read_text())
        if git("cat-file", "-e", f"{meta['git_commit']}^{{commit}}").returncode != 0:
            pytest.skip(f"commit {meta['git_commit']} is not in this clone (a shallow one): nothing to check against")
        recipe = git("show", f"{meta['git_commit']}:{meta['recipe']}")
        made_there = recipe.returncode == 0 and hashlib.sha256(recipe.stdout).hexdigest() == meta["recipe_sha256"]
        if not made_there or meta["git_dirty"]:
            mismatched.add(name)
    assert mismatched == NOT_MADE_AT_THEIR_COMMIT


def test_a_run_closes_with_its_models_beside_the_committed_policies_and_baselines(tmp_path):
    args = ["--algo", "dqn", "--stages", "perm1", "--steps-per-stage", "200", "--eval-freq", "200"]
    args += ["--eval-episodes", "2", "--no-video", "--no-progress", "--set", "dqn.hyperparameters.learning_starts=50"]
    done = _cli(*args, "--run-dir", str(tmp_path / "run"), cwd=tmp_path)
    assert done.returncode == 0, done.stderr[-2000:]
    rows = json.loads((tmp_path / "run" / "comparison.json").read_text())
    names = [r["policy"] for r in rows]
    assert names == ["this run: dqn", "committed: ppo", "committed: dqn", "committed: ddpg"] + [
        "baseline: greedy",
        "baseline: astar",
    ]
    assert rows[-1]["success_rate"] == 1.0  # A* on the empty map
    levels = json.loads((tmp_path / "run" / "baselines.json").read_text())["perm1"]
    assert rows[-2]["success_rate"] == levels["greedy"]["success_rate"]
    assert "the same 2 evaluation episodes for every row" in done.stdout and "committed: ddpg" in done.stdout
