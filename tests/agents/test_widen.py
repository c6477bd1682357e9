"""Starting a run from a model whose observation lacked an input (agents/widen.py)."""

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("stable_baselines3")

from uav_mujoco.agents.factory import ALGORITHM_CLASSES, build_model, make_vec_env  # noqa: E402
from uav_mujoco.agents.preset import AgentPreset  # noqa: E402
from uav_mujoco.agents.widen import added_inputs, load_widened  # noqa: E402
from uav_mujoco.errors import ConfigError  # noqa: E402

TINY = {"learning_starts": 50, "batch_size": 32, "buffer_size": 2000, "train_freq": 25, "gradient_steps": 2}


def _model(changes: dict):
    preset = AgentPreset.load("ddpg", "tuned").with_changes({"hyperparameters": TINY, **changes})
    venv = make_vec_env("perm2", preset, 0)
    return preset, venv, build_model(preset, venv, 0)


def test_a_model_without_the_offset_starts_a_run_that_observes_it_acting_as_before(tmp_path):
    _, source_venv, source = _model({})
    source.learn(total_timesteps=120)  # weights away from their initial values
    source.save(tmp_path / "source")
    preset, venv, _ = _model({"env": {"observe_offset": True}})
    widened, added = load_widened(
        tmp_path / "source.zip", venv, lambda v: build_model(preset, v, 1), ALGORITHM_CLASSES["ddpg"]
    )
    assert added == ["offset"] and widened.num_timesteps == source.num_timesteps
    obs = venv.reset()
    assert "offset" in obs and "offset" not in source_venv.observation_space.spaces
    for _ in range(5):
        obs["offset"] = np.random.default_rng(0).uniform(-0.5, 0.5, obs["offset"].shape).astype(np.float32)
        narrow = {k: v for k, v in obs.items() if k != "offset"}
        wide_action = widened.predict(obs, deterministic=True)[0]
        np.testing.assert_allclose(wide_action, source.predict(narrow, deterministic=True)[0], atol=1e-6)
        q_wide = widened.critic(widened.policy.obs_to_tensor(obs)[0], torch.zeros(1, 3))
        q_narrow = source.critic(source.policy.obs_to_tensor(narrow)[0], torch.zeros(1, 3))
        assert all(torch.allclose(a, b, atol=1e-5) for a, b in zip(q_wide, q_narrow))
        obs, *_ = venv.step(np.zeros((1, 3)))
    # the offset's columns start at zero and then learn
    widened.learn(total_timesteps=100, reset_num_timesteps=False)
    layer = widened.policy.critic.features_extractor.goal_net[0].weight
    assert torch.count_nonzero(layer[:, -3:]) > 0
    # the same observation loads the usual way
    assert load_widened(tmp_path / "source.zip", source_venv, None, ALGORITHM_CLASSES["ddpg"]) is None


def test_other_observation_changes_are_refused_naming_the_key():
    _, narrow, _ = _model({})
    _, other_map, _ = _model({"map_channels": ["occupancy", "visited"]})
    with pytest.raises(ConfigError, match="'map'"):
        added_inputs(narrow.observation_space, other_map.observation_space)
    _, wide, _ = _model({"env": {"observe_offset": True}})
    with pytest.raises(ConfigError, match="'offset'"):
        added_inputs(wide.observation_space, narrow.observation_space)
    assert added_inputs(narrow.observation_space, wide.observation_space) == ["offset"]


def _discrete(algorithm: str, channels: list[str]):
    hyper = {"ppo": {"n_steps": 64, "batch_size": 32, "n_epochs": 1}, "dqn": {**TINY, "learning_starts": 20}}
    changes = {"hyperparameters": hyper[algorithm], "map_channels": channels}
    preset = AgentPreset.load(algorithm, "tuned").with_changes(changes)
    venv = make_vec_env("perm3", preset, 0)
    return preset, venv, build_model(preset, venv, 0)


def _outputs(model, obs) -> torch.Tensor:
    tensor = model.policy.obs_to_tensor(obs)[0]
    if hasattr(model, "q_net"):
        return model.q_net(tensor)
    return model.policy.get_distribution(tensor).distribution.logits


@pytest.mark.parametrize("algorithm", ["dqn", "ppo"])
def test_a_model_gains_a_map_channel_by_name_and_acts_as_before_until_it_learns(tmp_path, algorithm):
    narrow = ("occupancy", "visited")
    wide = ("occupancy", "previous", "visited")  # the new channel between the old ones: copied by name
    _, source_venv, source = _discrete(algorithm, list(narrow))
    source.learn(total_timesteps=80)
    source.save(tmp_path / "source")
    preset, venv, _ = _discrete(algorithm, list(wide))
    widened, added = load_widened(
        tmp_path / "source.zip", venv, lambda v: build_model(preset, v, 1), ALGORITHM_CLASSES[algorithm], narrow, wide
    )
    assert added == ["map:previous"] and widened.num_timesteps == source.num_timesteps
    rng = np.random.default_rng(0)
    obs = venv.reset()
    for _ in range(4):
        obs["map"][:, 1] = rng.integers(0, 2, obs["map"][:, 1].shape)  # whatever the new channel says
        old = {**obs, "map": obs["map"][:, [0, 2]]}
        assert torch.allclose(_outputs(widened, obs), _outputs(source, old), atol=1e-5)
        obs, *_ = venv.step(rng.integers(27, size=venv.num_envs))
    widened.learn(total_timesteps=80, reset_num_timesteps=False)
    conv = next(m for m in widened.policy.modules() if isinstance(m, torch.nn.Conv3d))
    assert torch.count_nonzero(conv.weight[:, 1]) > 0  # the new channel's weights left zero by training
    # without the channel names a changed map is refused
    with pytest.raises(ConfigError, match="'map'"):
        added_inputs(source_venv.observation_space, venv.observation_space)
    with pytest.raises(ConfigError, match="'map'"):  # a channel dropped is not an addition
        added_inputs(venv.observation_space, source_venv.observation_space, wide, narrow)


def test_ppo_return_statistics_carry_over_to_a_run_with_a_wider_map(tmp_path):
    from stable_baselines3.common.vec_env import VecNormalize

    from uav_mujoco.agents.loading import restore_statistics, save_model

    _, narrow_venv, source = _discrete("ppo", ["occupancy", "visited"])
    assert isinstance(narrow_venv, VecNormalize)
    source.learn(total_timesteps=64 * narrow_venv.num_envs)  # the return statistics move off their start
    save_model(source, tmp_path / "source.zip", narrow_venv)
    _, wide_venv, _ = _discrete("ppo", ["occupancy", "visited", "movers_previous"])
    assert wide_venv.ret_rms.count != narrow_venv.ret_rms.count
    restore_statistics(tmp_path / "source.zip", wide_venv)
    assert wide_venv.ret_rms.count == narrow_venv.ret_rms.count
    np.testing.assert_allclose(wide_venv.ret_rms.var, narrow_venv.ret_rms.var)
