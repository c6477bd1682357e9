"""Prioritised replay for DDPG: the sampling follows the priorities, the importance weights and priority
updates against a hand computation, the checks where the settings enter, and a DDPG that trains with it."""

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("stable_baselines3")

from gymnasium import spaces  # noqa: E402

from uav_mujoco.agents.preset import AgentPreset  # noqa: E402
from uav_mujoco.agents.terms.prioritised_replay import EPSILON, PrioritisedDictReplayBuffer  # noqa: E402
from uav_mujoco.errors import ConfigError  # noqa: E402

SPACE = spaces.Dict({"x": spaces.Box(-1e6, 1e6, (1,))})
ACTIONS = spaces.Box(-1.0, 1.0, (3,))


def filled(count, alpha=1.0, beta=1.0, size=50):
    buffer = PrioritisedDictReplayBuffer(size, SPACE, ACTIONS, alpha=alpha, beta=beta)
    for i in range(count):
        obs, nxt = {"x": np.array([[i]], np.float32)}, {"x": np.array([[i + 0.5]], np.float32)}
        buffer.add(obs, nxt, np.zeros((1, 3), np.float32), np.array([float(i)]), np.array([False]), [{}])
    return buffer


def test_new_transitions_take_the_largest_priority_and_updates_set_error_plus_epsilon():
    buffer = filled(4)
    assert buffer.priorities[:4].tolist() == [1.0] * 4
    buffer.update_priorities(np.array([0, 2]), np.array([-3.0, 0.0]))
    assert buffer.priorities[:4].tolist() == pytest.approx([3.0 + EPSILON, 1.0, EPSILON, 1.0])
    assert buffer.max_priority == pytest.approx(3.0 + EPSILON)
    obs = {"x": np.array([[9]], np.float32)}
    buffer.add(obs, obs, np.zeros((1, 3), np.float32), np.array([0.0]), np.array([False]), [{}])
    assert buffer.priorities[4] == pytest.approx(3.0 + EPSILON)


def test_draws_follow_priority_to_the_alpha_and_weights_undo_them_to_the_beta():
    np.random.seed(0)
    buffer = filled(3, alpha=0.5, beta=1.0)
    buffer.update_priorities(np.array([0, 1, 2]), np.array([1.0, 4.0, 16.0]) - EPSILON)
    batch = buffer.sample(20000)
    drawn = batch.observations["x"].numpy().ravel().astype(int)
    expected = np.array([1.0, 2.0, 4.0]) / 7.0  # priorities ** 0.5
    assert np.bincount(drawn, minlength=3) / len(drawn) == pytest.approx(expected, abs=0.015)
    assert buffer.last_indices.tolist() == drawn.tolist()
    # w_i = (N P(i)) ** -1 over its maximum: the rarest transition has weight 1
    weights = {int(i): float(w) for i, w in zip(drawn, buffer.last_weights.numpy().ravel())}
    assert weights == pytest.approx({0: 1.0, 1: 0.5, 2: 0.25})
    uniform = filled(3, alpha=0.0)
    uniform.update_priorities(np.array([0, 1, 2]), np.array([1.0, 4.0, 16.0]))
    uniform.sample(64)
    assert torch.allclose(uniform.last_weights, torch.ones(64, 1))  # alpha 0 is uniform replay


def test_only_the_filled_part_is_drawn():
    buffer = filled(5, size=50)
    batch = buffer.sample(500)
    assert set(batch.observations["x"].numpy().ravel().astype(int)) <= set(range(5))


def test_bad_settings_are_refused_where_they_enter():
    with pytest.raises(ValueError, match="alpha=1.5 is invalid"):
        PrioritisedDictReplayBuffer(10, SPACE, ACTIONS, alpha=1.5)
    with pytest.raises(ValueError, match="n_envs=2 is invalid for prioritised replay"):
        PrioritisedDictReplayBuffer(10, SPACE, ACTIONS, n_envs=2)
    ddpg = AgentPreset.load("ddpg", "tuned")
    with pytest.raises(ConfigError, match=r"hyperparameters.prioritised_replay=2 is invalid: must be in \[0, 1\]"):
        ddpg.with_changes({"hyperparameters": {"prioritised_replay": 2}})
    with pytest.raises(ConfigError, match=r"prioritised_replay_beta=-0.1 is invalid: must be in \[0, 1\]"):
        ddpg.with_changes({"hyperparameters": {"prioritised_replay": 0.6, "prioritised_replay_beta": -0.1}})
    with pytest.raises(ConfigError, match="prioritised_replay=0.6 is invalid with n_envs=2"):
        ddpg.with_changes({"hyperparameters": {"prioritised_replay": 0.6}, "n_envs": 2})


def test_ddpg_trains_on_prioritised_batches_and_keeps_them_after_loading(tmp_path):
    from uav_mujoco.agents.factory import build_model, load_to_continue, make_vec_env

    hyper = {"prioritised_replay": 0.6, "learning_starts": 100, "batch_size": 32, "buffer_size": 2000}
    preset = AgentPreset.load("ddpg", "tuned").with_changes({"hyperparameters": hyper})
    model = build_model(preset, make_vec_env("perm2", preset, 0), 0)
    buffer = model.replay_buffer
    assert isinstance(buffer, PrioritisedDictReplayBuffer) and (buffer.alpha, buffer.beta) == (0.6, 0.4)
    before = [p.detach().clone() for p in model.critic.parameters()]
    model.learn(total_timesteps=300)
    assert any(not torch.equal(a, b) for a, b in zip(before, model.critic.parameters()))
    # the updated priorities are the critics' TD errors: no longer the value every new transition took
    trained = buffer.priorities[:100]
    assert len(np.unique(trained)) > 50 and np.all(trained >= EPSILON)
    model.save(tmp_path / "m.zip")
    again = load_to_continue(preset, tmp_path / "m.zip", make_vec_env("perm2", preset, 1), 1)
    assert isinstance(again.replay_buffer, PrioritisedDictReplayBuffer) and again.replay_buffer.alpha == 0.6
