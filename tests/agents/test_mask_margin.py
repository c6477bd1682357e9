"""The mask-margin term of DQN's loss: the shield's mask read from the observed map, the hinge that holds
masked moves below the best allowed one, and the DQN that trains with it."""

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("stable_baselines3")

from uav_mujoco.agents.preset import AgentPreset  # noqa: E402
from uav_mujoco.agents.terms.mask_margin import margin_loss, masked_moves  # noqa: E402
from uav_mujoco.env.actions import HOVER, direction_index  # noqa: E402
from uav_mujoco.errors import ConfigError  # noqa: E402


def margin_preset(margin=5.0, **changes):
    recipe = {
        "map_channels": ["occupancy", "visited"],
        "hyperparameters": {"mask_margin": margin, "learning_starts": 50, "batch_size": 32, "buffer_size": 2000},
    }
    return AgentPreset.load("dqn", "tuned").with_changes(recipe).with_changes(changes)


def test_the_mask_read_from_the_observed_map_is_the_envs_action_mask():
    env = margin_preset().make_env("perm6")
    obs, _ = env.reset(seed=3)
    rng = np.random.default_rng(0)
    masked_seen = 0
    for _ in range(120):
        mask = masked_moves(torch.as_tensor(obs["map"][None]), 0)[0].numpy()
        assert np.array_equal(mask, ~env.unwrapped.action_masks())
        masked_seen += int(mask.sum())
        obs, _, terminated, truncated, _ = env.step(int(rng.integers(27)))
        if terminated or truncated:
            obs, _ = env.reset()
    assert masked_seen > 0  # perm 6 puts walls beside the UAV
    env.close()


def test_a_wall_beside_the_uav_masks_the_move_into_it_and_the_diagonals_past_it():
    maps = torch.zeros(1, 2, 15, 15, 15)
    maps[0, 0, 8, 7, 7] = 1.0  # the face neighbour at +x
    mask = masked_moves(maps, 0)[0]
    assert mask[direction_index((1, 0, 0))] and mask[direction_index((1, 1, 0))] and mask[direction_index((1, 1, 1))]
    assert not mask[direction_index((0, 1, 0))] and not mask[direction_index((-1, 0, 0))] and not mask[HOVER]
    assert int(mask.sum()) == 9  # every move with dx = +1 sweeps that voxel
    assert not masked_moves(maps, 1).any()  # the other channel is empty


def test_the_margin_costs_the_best_masked_move_until_it_is_margin_below_the_best_allowed_one():
    q = torch.tensor([[1.0, 5.0, 4.0, 2.0], [3.0, 0.0, 0.0, 0.0], [0.0, 9.0, 0.0, 0.0]], requires_grad=True)
    masked = torch.tensor([[False, True, True, False], [False, True, False, False], [False] * 4])
    loss = margin_loss(q, masked, 1.0)
    # row 0: best allowed 2.0, best masked 5.0 pays 4.0 (4.0 waits its turn); row 1: 0.0 is 3 below;
    # row 2: nothing masked
    assert float(loss.detach()) == pytest.approx(4.0 / 3)
    loss.backward()
    third = pytest.approx(1.0 / 3)
    assert q.grad.tolist() == [[0.0, third, 0.0, 0.0], [0.0] * 4, [0.0] * 4]  # the allowed values are not moved


def test_dqn_learns_the_mask_faster_than_without_the_term_and_gets_it_back_when_loaded(tmp_path):
    from uav_mujoco.agents.factory import build_model, load_to_continue, make_vec_env
    from uav_mujoco.agents.terms.mask_margin import MaskMargin

    preset = margin_preset(hyperparameters={"learning_rate": 1e-3, "learning_starts": 300})
    venv = make_vec_env("perm6", preset, 0)
    excess = {}
    for margin in (5.0, 0.0):
        model = build_model(preset.with_changes({"hyperparameters": {"mask_margin": margin}}), venv, 0)
        model.learn(total_timesteps=300)  # fills the buffer; no update yet
        batch = model.replay_buffer.sample(256)
        masked = masked_moves(batch.observations["map"], 0)
        assert masked.any()
        model.train(gradient_steps=150, batch_size=64)
        with torch.no_grad():
            excess[margin] = float(margin_loss(model.q_net(batch.observations), masked, 5.0))
    # the control is the same update without the term, from the same seed and batches
    assert excess[5.0] < 0.5 * excess[0.0], excess
    model.save(tmp_path / "m.zip")
    loaded = load_to_continue(preset, tmp_path / "m.zip", venv, 0)  # the zip holds no terms: the preset does
    assert [(type(t), t.margin, t.channel) for t in loaded.terms] == [(MaskMargin, 5.0, 0)]
    venv.close()


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"map_channels": ["visited"]}, "mask_margin=5.0 needs the 'occupancy' map channel"),
        ({"hyperparameters": {"mask_margin": -1.0}}, "mask_margin=-1.0 is invalid: must be a finite number >= 0"),
    ],
)
def test_the_mask_margin_is_refused_where_the_mask_cannot_be_read(changes, message):
    with pytest.raises(ConfigError, match=message.replace("(", r"\(").replace(")", r"\)")):
        margin_preset().with_changes(changes)
