"""The agent presets: Table II, the tuned files, overrides and their errors."""

import json
from dataclasses import replace
from pathlib import Path

import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("stable_baselines3")

from uav_mujoco.agents.overrides import parse_assignment  # noqa: E402
from uav_mujoco.agents.preset import PRESET_FILES, AgentPreset  # noqa: E402
from uav_mujoco.agents.terms import REMOVED  # noqa: E402
from uav_mujoco.errors import ConfigError  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "training" / "run_curriculum.py"


def test_presets_hold_table_two():
    ppo, dqn, ddpg = (AgentPreset.load(a) for a in ("ppo", "dqn", "ddpg"))
    assert {
        k: getattr(ppo.hyperparameters, k)
        for k in ("learning_rate", "batch_size", "n_steps", "gamma", "ent_coef", "n_epochs")
    } == dict(learning_rate=3e-5, batch_size=1024, n_steps=2048, gamma=0.995, ent_coef=0.01, n_epochs=10)
    assert ppo.n_envs * ppo.hyperparameters.n_steps == 8192 and ppo.vec_normalize
    h = dqn.hyperparameters
    assert (
        h.learning_rate,
        h.batch_size,
        h.buffer_size,
        h.gamma,
        h.target_update_interval,
        h.train_freq,
        h.gradient_steps,
        h.exploration_initial_eps,
        h.exploration_final_eps,
        h.tau,
    ) == (1e-4, 256, 100_000, 0.995, 250, 4, 1, 1.0, 0.15, 0.005)
    h = ddpg.hyperparameters
    assert (
        h.learning_rate,
        h.critic_learning_rate,
        h.batch_size,
        h.buffer_size,
        h.tau,
        h.train_freq,
        h.gradient_steps,
        h.weight_decay,
    ) == (1e-4, 2e-5, 256, 25_000, 0.001, 200, 3, 1e-4)
    assert ddpg.ou_sigma == 0.2 and ddpg.action_mode == "continuous" and dqn.action_mode == "discrete"
    assert (ppo.reward, dqn.reward, ddpg.reward) == ("ppo", "dqn", "ddpg")


def test_preset_overrides():
    changed = AgentPreset.load("ppo").with_changes(parse_assignment("hyperparameters.gamma=0.9"))
    assert changed.hyperparameters.gamma == 0.9
    with pytest.raises(ConfigError, match="hyperparameters.gamma=.x. is invalid: must be a finite number"):
        AgentPreset.load("ppo").with_changes({"hyperparameters": {"gamma": "x"}})


@pytest.mark.parametrize("value", [-1, 1.5])
def test_a_bad_continued_schedule_is_refused_naming_the_field(value):
    with pytest.raises(ConfigError, match=rf"hyperparameters.gradient_steps_continued={value} is invalid: must be an"):
        AgentPreset.load("ddpg", "tuned").with_changes({"hyperparameters": {"gradient_steps_continued": value}})
    with pytest.raises(ConfigError, match="key 'gradient_steps_continued' is invalid"):
        AgentPreset.load("ppo").with_changes({"hyperparameters": {"gradient_steps_continued": 2}})


def test_set_assignments_split_into_shared_and_per_algorithm_changes():
    from uav_mujoco.agents.overrides import split_assignments

    shared, by_algorithm = split_assignments(
        ["map_channels=['occupancy','visited']", "ddpg.env.waypoint_snap=true", "ddpg.env.waypoint_origin='voxel'"]
    )
    assert shared == {"map_channels": ["occupancy", "visited"]}
    assert by_algorithm["ddpg"] == {"env": {"waypoint_snap": True, "waypoint_origin": "voxel"}}
    assert by_algorithm["ppo"] == by_algorithm["dqn"] == {}


def test_reward_scales_replace_table_one_scales_in_the_env_and_the_saved_settings():
    from uav_mujoco.agents.loading import saved_preset
    from uav_mujoco.env.rewards import TABLE_I_REWARDS

    preset = AgentPreset.load("ddpg", "tuned").with_changes(parse_assignment("reward_scales.step=-0.5"))
    reward = preset.make_env("perm2").unwrapped.config.reward
    assert reward.step == -0.5 and reward.dist == TABLE_I_REWARDS["ddpg"].dist == 4.0
    assert AgentPreset.load("ddpg").env_config("perm2").reward == TABLE_I_REWARDS["ddpg"]
    # a saved model flies the reward it trained with
    assert saved_preset("ddpg", {"preset": preset.to_dict()}, "x").env_config("perm2").reward == reward
    with pytest.raises(ConfigError, match="reward_scales.stpe is invalid: valid reward scales are goal, collision"):
        AgentPreset.load("ddpg").with_changes({"reward_scales": {"stpe": -0.5}})
    with pytest.raises(ConfigError, match="RewardConfig.step=nan is invalid: must be a finite number"):
        AgentPreset.load("ddpg").with_changes({"reward_scales": {"step": float("nan")}})
    with pytest.raises(ConfigError, match="key 'reward_scales' must be a table of RewardConfig fields"):
        AgentPreset.load("ddpg").with_changes({"reward_scales": 3})


def test_tuned_presets_change_only_what_they_list():
    paper, tuned = AgentPreset.load("dqn", "paper"), AgentPreset.load("dqn", "tuned")
    assert paper.hyperparameters.tau == 0.005 and tuned.hyperparameters.tau == 1.0
    assert replace(tuned.hyperparameters, tau=paper.hyperparameters.tau) == paper.hyperparameters
    assert (paper.preset_file, tuned.preset_file) == ("paper", "tuned")
    assert AgentPreset.load("ddpg", "tuned").hyperparameters.train_freq == 20
    from uav_mujoco.agents.factory import stage_gradient_steps

    # DDPG tuned: six updates per 20 env steps from new weights, two from trained ones; paper: 3 always
    schedules = {v: [stage_gradient_steps(AgentPreset.load("ddpg", v), c) for c in (False, True)] for v in PRESET_FILES}
    assert schedules == {"paper": [3, 3], "tuned": [6, 2]}
    assert stage_gradient_steps(AgentPreset.load("dqn", "tuned"), True) == 1
    assert stage_gradient_steps(AgentPreset.load("ppo", "tuned"), True) is None
    with pytest.raises(ConfigError, match="preset='fast' is invalid: must be one of paper, tuned"):
        AgentPreset.load("ppo", "fast")


@pytest.mark.parametrize("algorithm", ["ppo", "dqn", "ddpg"])
def test_an_agent_preset_round_trips_through_its_serialised_form(algorithm):
    for preset_file in PRESET_FILES:
        preset = AgentPreset.load(algorithm, preset_file)
        assert AgentPreset.from_dict(json.loads(json.dumps(preset.to_dict()))) == preset
    record = json.loads((ROOT / "results" / "policies" / algorithm / "policy.json").read_text())
    committed = AgentPreset.from_dict(record["preset"])
    # policy.json holds exactly the serialised preset, and the removed options (agents/terms: REMOVED) at "off"
    saved = {k: dict(v) if isinstance(v, dict) else v for k, v in record["preset"].items()}
    for table, removed in REMOVED.items():
        for name, off in removed.items():
            if name in saved.get(table, {}):
                assert saved[table].pop(name) == off, (table, name)
    assert committed.to_dict() == saved
    with pytest.raises(AttributeError):  # frozen
        committed.algorithm = "ppo"  # type: ignore[misc]


def test_typed_fields_refuse_what_they_cannot_hold_naming_the_field_and_the_valid_keys():
    ppo, ddpg = AgentPreset.load("ppo"), AgentPreset.load("ddpg", "tuned")
    for changes, message in (
        ({"hyperparameters": {"n_steps": 10.5}}, r"hyperparameters.n_steps=10.5 is invalid: must be an integer"),
        ({"hyperparameters": {"n_epochs": True}}, r"hyperparameters.n_epochs=True is invalid: must be a finite number"),
        ({"hyperparameters": {"batch_size": 0}}, r"hyperparameters.batch_size=0 is invalid: must be an integer >= 1"),
        (
            {"policy": {"n_critics": 2}},
            r"override policy key 'n_critics' is invalid: valid keys are conv2_padding, net_arch",
        ),
        ({"policy": {"net_arch": [64, 0]}}, r"policy.net_arch=\[64, 0\] is invalid: must be a list of layer widths"),
        ({"ou_sigma": 0.3}, r"key 'ou_sigma' is invalid: valid keys are"),
        ({"vec_normalize": "yes"}, r"vec_normalize='yes' is invalid: must be true or false"),
        ({"map_channels": ["occupancy", "walls"]}, r"walls"),
    ):
        with pytest.raises(ConfigError, match=message):
            ppo.with_changes(changes)
    assert ppo.with_changes({"hyperparameters": {"n_steps": 1e3}}).hyperparameters.n_steps == 1000  # integral float
    with pytest.raises(ConfigError, match=r"presets/dqn.toml key 'optimiser' is invalid for dqn: valid keys are"):
        AgentPreset.from_dict({**AgentPreset.load("dqn").to_dict(), "optimiser": "adam"}, "presets/dqn.toml")
    with pytest.raises(ConfigError, match=r"hyperparameters is incomplete"):
        AgentPreset.from_dict({"algorithm": "dqn", "hyperparameters": {"learning_rate": 1e-4}})
    assert ddpg.with_changes({"ou_sigma": 0.3}).ou_sigma == 0.3


def test_the_preset_is_the_route_to_its_env_and_refuses_to_change_what_it_trained_with():
    preset = AgentPreset.load("ddpg", "tuned").with_changes({"map_channels": ["occupancy", "visited"]})
    config = preset.env_config("perm3", max_episode_steps=9)
    assert config.action_mode == "continuous" and config.map.channels == ("occupancy", "visited")
    assert config.command_speed == 2.5 and config.observe_velocity and config.max_episode_steps == 9
    mixture = preset.make_env("perm2+perm6")
    assert mixture.observation_space["map"].shape[0] == 2
    mixture.close()
    with pytest.raises(ConfigError, match=r"action_mode=... is invalid here: an agent flies the action_mode"):
        preset.env_config("perm3", action_mode="waypoint")
