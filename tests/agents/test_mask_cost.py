"""The masked-probability term of PPO's loss: the probability of the moves the shield masks, and the PPO
that trains with it through its entropy bonus."""

import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("stable_baselines3")

from uav_mujoco.agents.mask_cost import masked_probability  # noqa: E402
from uav_mujoco.agents.mask_margin import masked_moves  # noqa: E402
from uav_mujoco.agents.preset import AgentPreset  # noqa: E402
from uav_mujoco.errors import ConfigError  # noqa: E402


def cost_preset(cost=2.0, **changes):
    recipe = {
        "map_channels": ["occupancy", "visited"],
        "n_envs": 2,
        "hyperparameters": {"mask_cost": cost, "n_steps": 128, "batch_size": 64, "n_epochs": 4, "learning_rate": 1e-3},
    }
    return AgentPreset.load("ppo", "tuned").with_changes(recipe).with_changes(changes)


def test_the_masked_probability_sums_the_masked_moves_probabilities():
    probabilities = torch.tensor([[0.5, 0.25, 0.25], [0.1, 0.2, 0.7]])
    masked = torch.tensor([[True, False, True], [False, False, False]])
    assert masked_probability(probabilities, masked).tolist() == [0.75, 0.0]


def rollout_masked_probability(model):
    """The mean probability the policy gives masked moves over its last rollout's observations."""
    buffer = model.rollout_buffer
    shapes = buffer.obs_shape  # the buffer is flattened once an update has read it
    obs = {key: buffer.to_torch(value).reshape(-1, *shapes[key]) for key, value in buffer.observations.items()}
    masked = masked_moves(obs["map"], 0)
    with torch.no_grad():
        mass = masked_probability(model.policy.get_distribution(obs).distribution.probs, masked)
    return float(mass.mean()), int(masked.any(dim=1).sum())


@pytest.mark.parametrize("cost", [0.0, 2.0])
def test_ppo_takes_probability_off_masked_moves_only_with_the_cost(tmp_path, cost):
    from uav_mujoco.agents.factory import ALGORITHM_CLASSES, build_model, make_vec_env

    preset = cost_preset(cost)
    venv = make_vec_env("perm6", preset, 0)
    model = build_model(preset, venv, 0)
    assert model.mask_cost == cost
    model.learn(total_timesteps=256)  # one rollout and its update
    model.n_epochs = 1
    before, with_mask = rollout_masked_probability(model)
    assert with_mask > 0  # perm 6 puts walls beside the UAV
    for _ in range(8):
        model.train()  # the same rollout again
    after, _ = rollout_masked_probability(model)
    if cost:
        assert after < 0.7 * before  # measured: 0.145 -> 0.060; without the cost 0.167 -> 0.170
        assert type(model.policy).evaluate_actions is model.policy.evaluate_actions.__func__  # hook removed
        model.save(tmp_path / "m.zip")
        assert ALGORITHM_CLASSES["ppo"].load(tmp_path / "m.zip", env=venv).mask_cost == cost
    else:
        assert after > 0.85 * before
    venv.close()


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"map_channels": ["visited"]}, "mask_cost=2.0 needs the 'occupancy' map channel"),
        ({"hyperparameters": {"mask_cost": -1.0}}, "mask_cost=-1.0 is invalid: must be a finite number >= 0"),
        ({"hyperparameters": {"ent_coef": 0.0}}, "mask_cost=2.0 rides on PPO's entropy bonus and needs ent_coef > 0"),
        ({"action_mode": "continuous"}, "mask_cost=2.0 needs moves to known voxels"),
    ],
)
def test_the_mask_cost_is_refused_where_it_cannot_work(changes, message):
    with pytest.raises(ConfigError, match=message.replace("(", r"\(").replace(")", r"\)")):
        cost_preset().with_changes(changes)
