"""The evaluation CLI and its parts: baselines with known results, model loading, bad arguments."""

from __future__ import annotations

import ast
import importlib.util
import json
from pathlib import Path

import numpy as np
import pytest

from uav_mujoco.agents.evaluation import evaluate, model_policy, outcome
from uav_mujoco.agents.factory import build_model, make_vec_env
from uav_mujoco.agents.loading import export_policy, infer_algorithm, load_model, save_model, vecnormalize_path
from uav_mujoco.agents.preset import AgentPreset
from uav_mujoco.env.baselines import make_baseline
from uav_mujoco.env.nav_env import make_env
from uav_mujoco.env.policies import outcome_figures

ROOT = Path(__file__).resolve().parents[2]
_spec = importlib.util.spec_from_file_location("evaluate_cli", ROOT / "training" / "evaluate.py")
evaluate_cli = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(evaluate_cli)
_probe_spec = importlib.util.spec_from_file_location("probe_cli", ROOT / "training" / "probe_timeouts.py")
probe_cli = importlib.util.module_from_spec(_probe_spec)
_probe_spec.loader.exec_module(probe_cli)
_grazing_spec = importlib.util.spec_from_file_location("grazing_cli", ROOT / "training" / "probe_grazing.py")
grazing_cli = importlib.util.module_from_spec(_grazing_spec)
_grazing_spec.loader.exec_module(grazing_cli)


@pytest.mark.parametrize("permutation", ["perm1", "perm2"])
def test_astar_follower_always_succeeds_without_movers(permutation):
    env = make_env(permutation)
    policy = make_baseline("astar", env)
    result = evaluate(policy, env, 15, seed_base=5_000_000, on_episode_start=policy.reset)
    assert result.success_rate == 1.0 and result.spl == pytest.approx(1.0, abs=0.01)  # lands within 3 cm
    assert result.median_success_path_ratio == pytest.approx(1.0, abs=0.01)
    assert result.mean_steps == pytest.approx(result.mean_optimal_length / 0.5, rel=0.35)


def test_the_path_ratio_is_the_median_over_successes_and_spl_counts_failures_as_zero():
    kinds = ["success", "success", "success", "static", "timeout"]
    figures = outcome_figures(kinds, [5.0, 6.0, 4.0, 1.0, 30.0], [4.0, 4.0, 4.0, 4.0, 4.0], [0.0] * 5, [1] * 5)
    assert figures["median_success_path_ratio"] == pytest.approx(1.25)  # of 1.25, 1.5 and 1.0
    assert figures["spl"] == pytest.approx((0.8 + 4 / 6 + 1.0) / 5)
    assert np.isnan(outcome_figures(["static"], [1.0], [4.0], [0.0], [1])["median_success_path_ratio"])


def test_greedy_succeeds_in_the_empty_arena_and_random_never_does():
    env = make_env("perm1")
    greedy = evaluate(make_baseline("greedy", env), env, 10, seed_base=5_000_000)
    assert greedy.success_rate == 1.0
    random = evaluate(make_baseline("random", env, seed=0), env, 10, seed_base=5_000_000)
    assert random.success_rate == 0.0 and random.collision_rate + random.timeout_rate == 1.0


def test_local_astar_sees_only_the_observation_and_beats_greedy_on_perm2():
    env = make_env("perm2")
    local = evaluate(make_baseline("local-astar", env), env, 20, seed_base=5_000_000)
    greedy = evaluate(make_baseline("greedy", env), env, 20, seed_base=5_000_000)
    assert local.success_rate >= 0.95 and local.success_rate > greedy.success_rate


def test_outcome_classification():
    assert outcome({"is_success": True, "collision": "none"}) == "success"
    assert outcome({"is_success": False, "collision": "dynamic"}) == "dynamic"
    assert outcome({"is_success": False, "collision": "none"}) == "timeout"


@pytest.mark.parametrize("algorithm", ["ppo", "dqn"])
def test_models_load_with_and_without_vecnormalize(tmp_path, algorithm, capsys):
    tiny = (
        {"n_steps": 32, "batch_size": 32}
        if algorithm == "ppo"
        else {"learning_starts": 10, "buffer_size": 200, "batch_size": 16}
    )
    preset = AgentPreset.load(algorithm).with_changes({"hyperparameters": tiny})
    venv = make_vec_env("perm1", preset, seed=0, n_envs=1)
    model = build_model(preset, venv, seed=0)
    model.learn(64)
    path = tmp_path / "m.zip"
    save_model(model, path, venv)
    assert vecnormalize_path(path).exists() == (algorithm == "ppo")
    assert infer_algorithm(path) == algorithm
    folder = export_policy(path, tmp_path / "policy", {"algorithm": algorithm})
    loaded = load_model(folder)
    assert loaded.algorithm == algorithm and (loaded.vec_normalize is not None) == (algorithm == "ppo")
    out = tmp_path / "table"
    assert (
        evaluate_cli.main(
            [
                "--model",
                str(folder),
                "--baselines",
                "greedy",
                "--permutations",
                "perm1",
                "--episodes",
                "2",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    rows = json.loads(out.with_suffix(".json").read_text())["rows"]
    assert [r["policy"] for r in rows] == ["policy", "greedy"] and rows[1]["success_rate"] == 1.0
    assert out.with_suffix(".csv").read_text().startswith("policy,permutation,")
    # each row ends with its provenance: the model file it read (by its sha256; none for a baseline)
    import hashlib
    from importlib import metadata

    assert rows[0]["model_sha256"] == hashlib.sha256((folder / "model.zip").read_bytes()).hexdigest()
    assert rows[1]["model_sha256"] == "" and len(rows[0]["commit"].removesuffix("+dirty")) == 40
    assert f"mujoco={metadata.version('mujoco')}" in rows[0]["packages"].split(";")
    assert list(rows[0])[-3:] == ["model_sha256", "commit", "packages"]
    obs, _ = make_env("perm1").reset(seed=0)
    action, _ = loaded.model.predict({k: v[None] for k, v in obs.items()}, deterministic=True)
    assert np.asarray(action).shape[0] == 1
    # the timeout probe flies the same policy folder and counts every episode's outcome
    capsys.readouterr()
    assert probe_cli.main(["--model", str(folder), "--permutation", "perm1", "--episodes", "2"]) == 0
    summary = capsys.readouterr().out.splitlines()[0]
    counts = ast.literal_eval(summary.split(": ", 1)[1])  # the printed {outcome: episodes} dict
    assert sum(counts.values()) == 2 and set(counts) <= {"success", "static", "dynamic", "timeout"}


def test_a_preset_env_table_reaches_training_saving_and_loading(tmp_path):
    from uav_mujoco.agents.overrides import parse_assignment

    preset = AgentPreset.load("ddpg").with_changes(parse_assignment("env.command_speed=2.5"))
    preset = preset.with_changes(parse_assignment("env.observe_velocity=true"))
    tiny = {"learning_starts": 10, "buffer_size": 200, "batch_size": 16, "train_freq": 16}
    preset = preset.with_changes({"hyperparameters": tiny})
    venv = make_vec_env("perm1", preset, seed=0, n_envs=1)
    assert "velocity" in venv.observation_space.spaces
    model = build_model(preset, venv, seed=0)
    assert model.policy.actor.features_extractor.with_velocity
    model.learn(48)
    path = tmp_path / "m.zip"
    save_model(model, path, venv)
    folder = export_policy(path, tmp_path / "policy", {"algorithm": "ddpg", "preset": preset.to_dict()})
    loaded = load_model(folder)
    env = loaded.make_env("perm2").unwrapped
    assert env.config.command_speed == 2.5 and env.config.observe_velocity
    result = evaluate(model_policy(loaded.model, None), loaded.make_env("perm1"), 2, 0)
    assert result.episodes == 2
    # the reward and action mode travel with the model too (a waypoint-mode DDPG flies waypoint moves)
    other = preset.with_changes({"action_mode": "waypoint", "reward": "dqn"})
    folder = export_policy(path, tmp_path / "waypoint", {"algorithm": "ddpg", "preset": other.to_dict()})
    config = load_model(folder).make_env("perm1").unwrapped.config
    assert config.action_mode == "waypoint" and config.reward.time == -0.05 and config.observe_velocity
    # the bare zip moved away from its settings: a clear error naming the mismatch and the fix
    alone = tmp_path / "elsewhere" / "m.zip"
    alone.parent.mkdir()
    alone.write_bytes(path.read_bytes())
    with pytest.raises(ValueError, match="expects observations .* keep the model inside its run folder"):
        load_model(alone, "ddpg").make_env("perm1")


@pytest.mark.parametrize(
    "change, message",
    [
        ("env.command_speed=9", "EnvConfig.command_speed=9 is invalid: must be <= the UAV's max_speed=4"),
        ("env.reward=1", "env.reward is invalid in a preset: it is set by the preset's own keys"),
        ("env.speed=1", "env.speed is invalid: valid EnvConfig fields are command_speed, control_period"),
        ("env=3", "key 'env' must be a table of EnvConfig fields"),
    ],
)
def test_bad_preset_env_tables_are_refused(change, message):
    from uav_mujoco.agents.overrides import parse_assignment
    from uav_mujoco.errors import ConfigError

    with pytest.raises(ConfigError, match=message):
        AgentPreset.load("ddpg").with_changes(parse_assignment(change))


CLIS = {"evaluate": evaluate_cli.parse_args, "probe": probe_cli.main, "grazing": grazing_cli.main}
"""The argument parsers of ``training/evaluate.py``, ``training/probe_timeouts.py`` and ``probe_grazing.py``."""


@pytest.mark.parametrize(
    "cli, argv, message",
    [
        (
            "evaluate",
            ["--baselines", "astar", "--permutations", "perm9"],
            "--permutations='perm9' is invalid: valid values are perm1",
        ),
        (
            "evaluate",
            ["--baselines", "dijkstra"],
            "--baselines='dijkstra' is invalid: valid values are astar, local-astar, greedy",
        ),
        ("evaluate", [], "nothing to evaluate"),
        ("evaluate", ["--baselines", "greedy", "--episodes", "0"], "--episodes=0 is invalid"),
        (
            "evaluate",
            ["--model", "no/such/model.zip"],
            "--model='no/such/model.zip' is invalid: give ppo, dqn, ddpg, ddpg_snap, dqn_rehearsal, ppo_rehearsal, "
            "multi or an existing policy folder or zip",
        ),
        ("evaluate", ["--baselines", "greedy", "--uavs", "0"], "--uavs='0' is invalid: every count must be from 1"),
        ("evaluate", ["--baselines", "greedy", "--uavs", "two"], "--uavs='two' is invalid: give comma-separated"),
        ("evaluate", ["--baselines", "astar", "--uavs", "2"], "--uavs takes the baselines greedy and local-astar"),
        ("evaluate", ["--baselines", "greedy", "--uavs", "2", "--shield"], "has no --shield yet: leave it out"),
        ("probe", ["--model", "m", "--episodes", "0"], "--episodes=0 is invalid: must be >= 1"),
        ("probe", ["--model", "m", "--tail", "1"], "--tail=1 is invalid: must be >= 2"),
        ("probe", ["--model", "m", "--permutation", "perm9"], "invalid choice: 'perm9'"),
        ("probe", ["--model", "no/such/model.zip"], "--model='no/such/model.zip' is invalid: no such file"),
        ("grazing", ["--model", "ddpg", "--episodes", "0"], "--episodes=0 is invalid: must be >= 1"),
        ("grazing", ["--model", "ddpg", "--bend", "nan"], "--bend=nan is invalid: must be a number > 0"),
        ("grazing", ["--model", "no/such/model.zip"], "--model='no/such/model.zip' is invalid: give ppo, dqn"),
    ],
)
def test_bad_arguments_are_refused_with_the_valid_values(cli, argv, message, capsys):
    with pytest.raises(SystemExit) as exit_info:
        CLIS[cli](argv)
    assert exit_info.value.code == 2
    assert message in capsys.readouterr().err


def test_probe_grazing_reports_the_bent_share_and_each_static_hit(tmp_path, capsys):
    assert grazing_cli.main(["--model", "dqn", "--episodes", "1"]) == 2  # no velocity commands to bend
    assert "--model='dqn' flies 'discrete' actions: give a velocity-command policy" in capsys.readouterr().err
    out = tmp_path / "grazing.json"
    argv = ["--model", "ddpg", "--permutation", "perm2", "--episodes", "2", "--seed-start", "50000000"]
    assert grazing_cli.main([*argv, "--out", str(out)]) == 0
    figures = json.loads(out.read_text())
    assert figures["episodes"] == 2 and figures["steps"] >= 2 and 0.0 <= figures["bent_share"] <= 1.0
    assert figures["static_hits"] == len(figures["hits"])
    assert all(h["failure"].startswith("static_") for h in figures["hits"])


def test_evaluate_with_uavs_reports_per_uav_rows_with_the_uav_collision_rate(tmp_path):
    out = tmp_path / "swarm"
    argv = ["--baselines", "greedy,local-astar", "--permutations", "perm1", "--uavs", "1,3", "--episodes", "2"]
    assert evaluate_cli.main([*argv, "--out", str(out)]) == 0
    rows = json.loads(out.with_suffix(".json").read_text())["rows"]
    assert [(r["policy"], r["n_uavs"], r["uav_episodes"]) for r in rows] == [
        ("greedy", 1, 2),
        ("greedy", 3, 6),
        ("local-astar", 1, 2),
        ("local-astar", 3, 6),
    ]
    for row in rows:
        kinds = (
            "success_rate",
            "static_collision_rate",
            "dynamic_collision_rate",
            "uav_collision_rate",
            "timeout_rate",
        )
        assert sum(row[k] for k in kinds) == pytest.approx(1.0)
    assert "uav_collision_rate" in out.with_suffix(".csv").read_text().splitlines()[0]
    single = [r for r in rows if r["n_uavs"] == 1 and r["policy"] == "greedy"][0]
    one = evaluate(make_baseline("greedy", make_env("perm1")), make_env("perm1"), 2, 5_000_000)
    assert single["success_rate"] == one.success_rate and single["spl"] == pytest.approx(one.spl)


def test_an_unreadable_model_is_a_clear_error(tmp_path, capsys):
    bad = tmp_path / "broken.zip"
    bad.write_bytes(b"not a zip")
    assert evaluate_cli.main(["--model", str(bad), "--permutations", "perm1", "--episodes", "1"]) == 2
    assert "not a readable SB3 model zip" in capsys.readouterr().err


def test_a_policy_record_from_before_presets_were_saved_still_flies_its_env(tmp_path):
    """Older policy.json files held only the env keys (reward, action_mode, map_channels, env)."""
    import json
    import shutil

    from uav_mujoco.agents.loading import MODEL_FILE

    committed = ROOT / "results" / "policies" / "ddpg_snap"
    folder = tmp_path / "old"
    folder.mkdir()
    shutil.copy(committed / MODEL_FILE, folder / MODEL_FILE)
    preset = json.loads((committed / "policy.json").read_text())["preset"]
    legacy = {"algorithm": "ddpg", "variant": "tuned", **{k: preset[k] for k in ("action_mode", "map_channels", "env")}}
    (folder / "policy.json").write_text(json.dumps(legacy))
    loaded = load_model(folder)
    env = loaded.make_env("perm2")
    assert env.observation_space == loaded.model.observation_space
    assert env.unwrapped.config.action_mode == "waypoint" and env.unwrapped.config.waypoint_snap
    env.close()
