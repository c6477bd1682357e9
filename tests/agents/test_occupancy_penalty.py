import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("stable_baselines3")

from uav_mujoco.agents.preset import AgentPreset  # noqa: E402
from uav_mujoco.agents.terms.occupancy_penalty import move_end, occupied_share  # noqa: E402
from uav_mujoco.errors import ConfigError  # noqa: E402

C = 7  # centre index of a 15^3 map


def one_wall(offset, channels=1, channel=0):
    maps = torch.zeros(1, channels, 15, 15, 15, dtype=torch.uint8)
    maps[0, channel, C + offset[0], C + offset[1], C + offset[2]] = 1
    return maps


def test_occupied_share_weighs_the_moves_an_action_rounds_toward():
    maps = one_wall((1, 1, -1))
    share = lambda u: float(occupied_share(maps, torch.tensor([u], dtype=torch.float32), 0)[0])  # noqa: E731
    assert share([1.0, 1.0, -1.0]) == pytest.approx(1.0)  # straight into the occupied corner
    assert share([1.0, 1.0, 0.0]) == 0.0 and share([0.0, 0.0, 0.0]) == 0.0 and share([-1.0, -1.0, 1.0]) == 0.0
    assert share([0.5, 0.5, -0.5]) == pytest.approx(0.125)  # trilinear: 0.5 on the corner per axis
    # the UAV's own voxel never counts, and another channel is not read
    assert float(occupied_share(one_wall((0, 0, 0)), torch.zeros(1, 3), 0)[0]) == 0.0
    assert float(occupied_share(one_wall((1, 1, -1), channels=2, channel=1), torch.tensor([[1.0, 1.0, -1.0]]), 0)) == 0
    # its gradient points into the wall, so the actor loss pushes the action off it
    u = torch.tensor([[0.9, 0.9, -0.9]], requires_grad=True)
    occupied_share(maps, u, 0).sum().backward()
    assert u.grad[0, 0] > 0 and u.grad[0, 1] > 0 and u.grad[0, 2] < 0


def penalised_preset(scale=30.0, **changes):
    recipe = {
        "action_mode": "waypoint",
        "map_channels": ["visited", "occupancy"],
        "env": {"waypoint_origin": "voxel", "waypoint_snap": True},
        "hyperparameters": {"occupancy_penalty": scale, "learning_starts": 50, "batch_size": 32, "train_freq": 25},
    }
    return AgentPreset.load("ddpg", "tuned").with_changes(recipe).with_changes(changes)


def test_ddpg_gets_the_penalty_as_an_actor_cost_on_its_occupancy_channel_and_gets_it_back_when_loaded(tmp_path):
    from uav_mujoco.agents.factory import build_model, load_to_continue, make_vec_env
    from uav_mujoco.agents.terms.occupancy_penalty import OccupancyPenalty

    preset = penalised_preset(hyperparameters={"buffer_size": 2000})
    venv = make_vec_env("perm2", preset, 0)
    model = build_model(preset, venv, 0)
    (term,) = model.terms
    assert isinstance(term, OccupancyPenalty) and term.channel == 1  # 'occupancy' is the second channel here
    model.learn(total_timesteps=120)
    batch = model.replay_buffer.sample(32)
    actions = torch.rand(32, 3) * 2 - 1
    with torch.no_grad():
        share = occupied_share(batch.observations["map"], actions, 1).unsqueeze(1)
        assert share.max() > 0  # perm 2's walls do reach some of these moves
        assert torch.equal(term.actor_cost(model, batch.observations, actions), 30.0 * share)
    model.save(tmp_path / "m")
    loaded = load_to_continue(preset, tmp_path / "m.zip", venv, 0)  # the zip holds no terms: the preset does
    assert [(type(t), t.scale, t.channel, t.reach) for t in loaded.terms] == [(OccupancyPenalty, 30.0, 1, 0.0)]
    venv.close()


def test_continuous_commands_are_penalised_where_they_end_from_the_observed_offset():
    from uav_mujoco.agents.factory import build_model, make_vec_env

    maps = one_wall((1, 0, 0))
    offset = torch.tensor([[0.3, 0.0, 0.0]])
    still = torch.zeros(1, 3)
    # hovering 0.3 voxels off the centre toward a wall already weighs 0.3 on it; a waypoint action does not
    assert float(occupied_share(maps, move_end({"offset": offset}, still, 1.0), 0)[0]) == pytest.approx(0.3)
    assert float(occupied_share(maps, move_end({"offset": offset}, still, 0.0), 0)[0]) == 0.0
    toward = move_end({"offset": offset}, torch.tensor([[0.5, 0.0, 0.0]]), 2.0)
    assert toward.tolist() == [[1.0, 0.0, 0.0]]  # clamped to the neighbour voxel
    changes = {"action_mode": "continuous", "env": {"observe_offset": True}}
    preset = penalised_preset(hyperparameters={"buffer_size": 2000}).with_changes(changes)
    assert preset.occupancy_reach == pytest.approx(2.5 * 0.2 / 0.5)  # the tuned preset's 2.5 m/s, 0.2 s, 0.5 m
    venv = make_vec_env("perm2", preset, 0)
    model = build_model(preset, venv, 0)
    (term,) = model.terms
    assert term.reach == pytest.approx(1.0)
    model.learn(total_timesteps=120)
    batch = model.replay_buffer.sample(32)
    actions = torch.rand(32, 3) * 2 - 1
    with torch.no_grad():
        ends = (batch.observations["offset"] + actions).clamp(-1, 1)
        share = occupied_share(batch.observations["map"], ends, 1).unsqueeze(1)
        assert torch.allclose(term.actor_cost(model, batch.observations, actions), 30.0 * share)
    venv.close()


@pytest.mark.parametrize(
    "changes, message",
    [
        ({"hyperparameters": {"occupancy_penalty": -1.0}}, "hyperparameters.occupancy_penalty=-1.0 is invalid"),
        ({"action_mode": "continuous"}, "with action_mode 'continuous' needs env.observe_offset = true"),
        ({"env": {"waypoint_origin": "position", "waypoint_snap": False}}, "waypoint_origin='position'"),
        ({"map_channels": ["visited"]}, "needs the 'occupancy' map channel; map_channels=['visited']"),
    ],
)
def test_occupancy_penalty_is_refused_where_it_cannot_read_the_moves_target(changes, message):
    with pytest.raises(ConfigError, match=message.replace("[", r"\[").replace("]", r"\]").replace("(", r"\(")):
        penalised_preset(**changes)


def test_dqn_and_ppo_presets_have_no_occupancy_penalty():
    for algorithm in ("ppo", "dqn"):
        with pytest.raises(ConfigError, match="override hyperparameters key 'occupancy_penalty' is invalid"):
            AgentPreset.load(algorithm).with_changes({"hyperparameters": {"occupancy_penalty": 1.0}})
