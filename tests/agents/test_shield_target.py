"""The shield-target term of DDPG's actor loss: the gap to the velocity shield's command, read where it can
bend one, and the model's critic minus that gap in the actor loss."""

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("stable_baselines3")

from uav_mujoco.agents.preset import AgentPreset  # noqa: E402
from uav_mujoco.agents.terms.shield_target import near_walls, shield_gap  # noqa: E402
from uav_mujoco.env.config import EnvConfig  # noqa: E402
from uav_mujoco.env.shield import safe_velocity  # noqa: E402
from uav_mujoco.errors import ConfigError  # noqa: E402

C = 7  # centre index of a 15^3 map
LIMITS = EnvConfig(action_mode="continuous", command_speed=2.5).velocity_limits


def batch_with_wall_at(cells, n=4):
    maps = torch.zeros(n, 2, 15, 15, 15)
    for b, cell in enumerate(cells):
        if cell is not None:
            maps[b, 1, C + cell[0], C + cell[1], C + cell[2]] = 1.0
    return {"map": maps, "offset": torch.zeros(n, 3), "velocity": torch.zeros(n, 3)}


def test_the_gap_is_the_distance_to_the_shields_command_and_zero_where_nothing_is_near():
    obs = batch_with_wall_at([(1, 0, 0), None, (3, 0, 0), (0, 0, -2)])
    obs["offset"][0, 0] = 0.2
    actions = torch.tensor([[1.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.3, 0.2, -1.0]])
    assert near_walls(obs["map"], 1).tolist() == [True, False, False, True]  # (3, 0, 0) is beyond the shield's reach
    gap = shield_gap(obs, actions, 1, LIMITS)
    for b in (0, 3):
        occupancy = obs["map"][b, 1].numpy() > 0.5
        offset = obs["offset"][b].numpy() * LIMITS.voxel
        safe = safe_velocity(actions[b].numpy(), offset, np.zeros(3), occupancy, LIMITS)
        assert float(gap[b]) == pytest.approx(float(((actions[b].numpy() - safe) ** 2).sum()), abs=1e-6)
    assert float(gap[0]) > 0.5  # full speed into the face neighbour is bent hard
    assert float(gap[1]) == 0.0 and float(gap[2]) == 0.0
    assert float(shield_gap(obs, torch.tensor([[-1.0, 0.0, 0.0]] * 4), 1, LIMITS)[0]) == 0.0  # away: safe already


def test_the_gap_pulls_the_command_toward_the_shields_and_reads_a_sample_scaled_to_the_batch():
    obs = batch_with_wall_at([(1, 0, 0)] * 4)
    u = torch.tensor([[1.0, 0.0, 0.0]] * 4, requires_grad=True)
    gap = shield_gap(obs, u, 1, LIMITS, samples=2)
    assert (gap[2:] == 0).all() and torch.allclose(gap[:2], gap[0].expand(2))
    single = shield_gap(obs, u.detach(), 1, LIMITS, samples=4)
    assert float(gap.detach().mean()) == pytest.approx(float(single.mean()), rel=1e-6)  # 2 read, weighted by 4 / 2
    gap.sum().backward()
    assert u.grad[0, 0] > 0  # descending the gap lowers the speed into the wall


def shield_preset(pull=30.0, **changes):
    recipe = {
        "action_mode": "continuous",
        "map_channels": ["visited", "occupancy"],
        "env": {"observe_offset": True},
        "hyperparameters": {"shield_target": pull, "learning_starts": 50, "batch_size": 32, "train_freq": 25},
    }
    return AgentPreset.load("ddpg", "tuned").with_changes(recipe).with_changes(changes)


def test_ddpg_gets_the_shield_target_as_an_actor_cost_of_the_gap_and_gets_it_back_when_loaded(tmp_path):
    from uav_mujoco.agents.factory import build_model, load_to_continue, make_vec_env
    from uav_mujoco.agents.terms.shield_target import ShieldTarget

    preset = shield_preset(hyperparameters={"buffer_size": 2000})
    venv = make_vec_env("perm2", preset, 0)
    model = build_model(preset, venv, 0)
    model.learn(total_timesteps=120)
    (term,) = model.terms
    assert isinstance(term, ShieldTarget) and term.limits == LIMITS and term.channel == 1
    batch = model.replay_buffer.sample(32)
    actions = torch.ones(32, 3)
    with torch.no_grad():
        gap = shield_gap(batch.observations, actions, 1, LIMITS).unsqueeze(1)
        assert gap.max() > 0 and torch.equal(term.actor_cost(model, batch.observations, actions), 30.0 * gap)
    model.save(tmp_path / "m.zip")
    loaded = load_to_continue(preset, tmp_path / "m.zip", venv, 0)
    assert [(type(t), t.pull, t.limits) for t in loaded.terms] == [(ShieldTarget, 30.0, LIMITS)]
    venv.close()


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"action_mode": "waypoint", "env": {"waypoint_origin": "voxel"}}, "needs action_mode 'continuous'"),
        ({"env": {"observe_offset": False}}, "env.observe_offset = env.observe_velocity = true"),
        ({"map_channels": ["visited"]}, "needs the 'occupancy' map channel"),
        ({"hyperparameters": {"shield_target": -1.0}}, "shield_target=-1.0 is invalid: must be a finite number >= 0"),
    ],
)
def test_the_shield_target_is_refused_where_the_shield_cannot_be_read(changes, message):
    with pytest.raises(ConfigError, match=message.replace("(", r"\(").replace(")", r"\)")):
        shield_preset().with_changes(changes)
