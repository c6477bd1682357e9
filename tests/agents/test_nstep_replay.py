"""n-step returns on dict observations: the sums, cuts and discounts against a hand computation, and the
agents that train with them."""

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("stable_baselines3")

from gymnasium import spaces  # noqa: E402
from stable_baselines3.common.buffers import DictReplayBuffer  # noqa: E402

from uav_mujoco.agents.nstep_replay import NStepDictReplayBuffer  # noqa: E402
from uav_mujoco.agents.preset import AgentPreset  # noqa: E402
from uav_mujoco.errors import ConfigError  # noqa: E402

SPACE = spaces.Dict({"x": spaces.Box(-1e6, 1e6, (1,)), "y": spaces.Box(-1e6, 1e6, (2,))})
GAMMA = 0.9


def filled(buffer, steps):
    """Store ``steps`` transitions: (reward, done, truncated) each; observation i holds i, its next i + 0.5."""
    for i, (reward, done, truncated) in enumerate(steps):
        obs = {"x": np.array([[i]], np.float32), "y": np.array([[i, -i]], np.float32)}
        nxt = {"x": np.array([[i + 0.5]], np.float32), "y": np.array([[i + 0.5, -i]], np.float32)}
        info = {"TimeLimit.truncated": truncated}
        buffer.add(obs, nxt, np.array([[i % 3]]), np.array([reward]), np.array([done or truncated]), [info])
    return buffer


def make(n_steps, size=20):
    return NStepDictReplayBuffer(
        size, SPACE, spaces.Discrete(3), handle_timeout_termination=True, n_steps=n_steps, gamma=GAMMA
    )


# rewards 1, 2, 3, ...; step 3 ends an episode (a collision), step 6 is truncated, step 9 is the last written
STEPS = [(i + 1.0, i == 3, i == 6) for i in range(10)]


def expected(i, n):
    """The hand computation: (return, discount, done, index of the next observation)."""
    total, k = 0.0, 0
    for j in range(i, min(i + n, len(STEPS))):
        reward, done, truncated = STEPS[j]
        total += GAMMA**k * reward
        k += 1
        if done or truncated or j == len(STEPS) - 1:
            return total, GAMMA**k, float(done), j
    return total, GAMMA**k, 0.0, i + n - 1


@pytest.mark.parametrize("n", [1, 3, 5])
def test_the_sums_stop_at_an_episodes_end_a_truncation_and_the_last_step_written(n):
    buffer = filled(make(n), STEPS)
    batch = buffer._get_samples(np.arange(10))
    for i in range(10):
        total, discount, done, last = expected(i, n)
        assert float(batch.rewards[i]) == pytest.approx(total, rel=1e-6)
        assert float(batch.discounts[i]) == pytest.approx(discount, rel=1e-6)
        assert float(batch.dones[i]) == done
        assert float(batch.next_observations["x"][i]) == last + 0.5
        assert batch.next_observations["y"][i].tolist() == [last + 0.5, -last]
        assert float(batch.observations["x"][i]) == i and int(batch.actions[i]) == i % 3
    assert buffer.timeouts[9, 0] == 0.0  # the temporary cut at the last step written is undone


def test_one_step_is_the_plain_dict_buffers_sample():
    plain = filled(DictReplayBuffer(20, SPACE, spaces.Discrete(3), handle_timeout_termination=True), STEPS)
    one = filled(make(1), STEPS)
    a, b = plain._get_samples(np.arange(10)), one._get_samples(np.arange(10))
    assert torch.equal(a.rewards, b.rewards) and torch.equal(a.dones, b.dones)
    assert all(torch.equal(a.next_observations[k], b.next_observations[k]) for k in SPACE.spaces)
    assert torch.allclose(b.discounts, torch.full_like(b.discounts, GAMMA))


def test_a_full_ring_does_not_sum_across_the_write_position():
    buffer = filled(make(4, size=6), [(1.0, False, False)] * 9)  # wrapped: the last written is index 2
    batch = buffer._get_samples(np.array([1, 2]))
    assert float(batch.rewards[0]) == pytest.approx(1 + GAMMA)  # 1, then 2 (the newest) and the cut
    assert float(batch.rewards[1]) == pytest.approx(1.0) and float(batch.dones[1]) == 0.0


def test_bad_settings_are_refused_where_they_enter():
    with pytest.raises(ValueError, match="n_steps=0 is invalid"):
        make(0)
    with pytest.raises(ConfigError, match=r"hyperparameters.n_step_returns=0 is invalid: must be an integer >= 1"):
        AgentPreset.load("dqn", "tuned").with_changes({"hyperparameters": {"n_step_returns": 0}})
    with pytest.raises(ConfigError, match=r"n_step_returns=2.5 is invalid: must be an integer"):
        AgentPreset.load("ddpg", "tuned").with_changes({"hyperparameters": {"n_step_returns": 2.5}})
    with pytest.raises(ConfigError, match="collision_replay=0.1 is invalid with hyperparameters.n_step_returns=3"):
        AgentPreset.load("dqn", "tuned").with_changes(
            {
                "map_channels": ["occupancy", "visited"],
                "collision_replay": 0.1,
                "hyperparameters": {"n_step_returns": 3},
            }
        )


@pytest.mark.parametrize("algorithm", ["dqn", "ddpg"])
def test_the_agents_train_on_n_step_batches_and_keep_them_after_loading(algorithm, tmp_path):
    from uav_mujoco.agents.factory import build_model, load_to_continue, make_vec_env

    hyper = {"n_step_returns": 3, "learning_starts": 100, "batch_size": 32, "buffer_size": 2000}
    preset = AgentPreset.load(algorithm, "tuned").with_changes({"hyperparameters": hyper})
    model = build_model(preset, make_vec_env("perm2", preset, 0), 0)
    assert isinstance(model.replay_buffer, NStepDictReplayBuffer) and model.replay_buffer.n_steps == 3
    assert model.replay_buffer.gamma == preset.hyperparameters.gamma
    model.learn(total_timesteps=300)
    batch = model.replay_buffer.sample(64)
    # every discount is gamma ** k for k <= 3 steps summed, most of them the full three
    gamma = preset.hyperparameters.gamma
    k = np.log(batch.discounts.numpy().ravel()) / np.log(gamma)
    assert np.allclose(k, np.round(k), atol=1e-3) and set(np.round(k).astype(int)) <= {1, 2, 3}
    assert np.mean(np.round(k) == 3) > 0.5
    model.save(tmp_path / "m.zip")
    again = load_to_continue(preset, tmp_path / "m.zip", make_vec_env("perm2", preset, 1), 1)
    assert isinstance(again.replay_buffer, NStepDictReplayBuffer) and again.replay_buffer.n_steps == 3
