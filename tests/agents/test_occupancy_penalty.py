import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("stable_baselines3")

from uav_mujoco.agents.occupancy_penalty import move_end, occupied_share, path_contact, servo_end, sphere_contact  # noqa: E402
from uav_mujoco.agents.preset import AgentPreset  # noqa: E402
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


def test_ddpg_actor_reads_the_critic_minus_the_penalty_and_keeps_it_after_loading(tmp_path):
    from uav_mujoco.agents.factory import DDPGTwoRates, build_model, make_vec_env

    preset = penalised_preset(hyperparameters={"buffer_size": 2000})
    venv = make_vec_env("perm2", preset, 0)
    model = build_model(preset, venv, 0)
    assert model.occupancy_channel == 1  # 'occupancy' is the second channel here
    model.learn(total_timesteps=120)
    batch = model.replay_buffer.sample(32)
    actions = torch.rand(32, 3) * 2 - 1
    critic = model.critic
    with torch.no_grad():
        plain = type(critic).q1_forward(critic, batch.observations, actions)
        share = occupied_share(batch.observations["map"], actions, 1).unsqueeze(1)
        assert torch.allclose(critic.q1_forward(batch.observations, actions), plain - 30.0 * share)
        # the critic's own loss reads its forward, which stays the plain value
        assert torch.allclose(critic(batch.observations, actions)[0], plain)
    assert share.max() > 0  # perm 2's walls do reach some of these moves
    model.save(tmp_path / "m")
    loaded = DDPGTwoRates.load(tmp_path / "m", env=venv)
    assert loaded.occupancy_penalty == 30.0 and loaded.occupancy_channel == 1
    with torch.no_grad():
        again = loaded.critic.q1_forward(batch.observations, actions)
        assert torch.allclose(
            again, type(loaded.critic).q1_forward(loaded.critic, batch.observations, actions) - 30.0 * share
        )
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
    assert model.occupancy_reach == pytest.approx(1.0)
    model.learn(total_timesteps=120)
    batch = model.replay_buffer.sample(32)
    actions = torch.rand(32, 3) * 2 - 1
    with torch.no_grad():
        plain = type(model.critic).q1_forward(model.critic, batch.observations, actions)
        ends = (batch.observations["offset"] + actions).clamp(-1, 1)
        share = occupied_share(batch.observations["map"], ends, 1).unsqueeze(1)
        assert torch.allclose(model.critic.q1_forward(batch.observations, actions), plain - 30.0 * share)
    venv.close()


def test_sphere_contact_costs_only_a_body_that_comes_near_a_mapped_voxel():
    maps = one_wall((1, 0, 0))
    contact = lambda p, r=0.4: float(sphere_contact(maps, torch.tensor([p]), 0, r)[0])  # noqa: E731
    assert contact([0.0, 0.0, 0.0]) == 0.0 and contact([0.05, 0.0, 0.0]) == 0.0  # 0.45 voxels from the wall
    assert contact([0.3, 0.0, 0.0]) == pytest.approx(1.0 - 0.2 / 0.4)  # 0.2 voxels from its face
    assert contact([-0.3, 0.4, 0.4]) == 0.0  # off centre, away from the wall
    assert contact([0.4, 0.45, 0.0]) > 0.0  # diagonally near its edge
    # a command toward the wall is costed half way and at its end; its gradient points into the wall
    offset = torch.tensor([[0.2, 0.0, 0.0]])
    u = torch.tensor([[0.2, 0.0, 0.0]], requires_grad=True)
    cost = path_contact({"map": maps, "offset": offset}, u, 1.0, 0, 0.4)
    assert float(cost) == pytest.approx(1.0 - 0.1 / 0.4)  # its end is 0.1 voxels from the face
    cost.sum().backward()
    assert u.grad[0, 0] > 0 and u.grad[0, 1] == 0
    away = path_contact({"map": maps, "offset": offset}, torch.tensor([[-0.5, 0.0, 0.0]]), 1.0, 0, 0.4)
    assert float(away) == 0.0  # half way it is 0.45 voxels from the face


def test_servo_end_is_where_the_shields_flight_model_ends_the_step():
    from dataclasses import asdict

    import numpy as np

    from uav_mujoco.env.config import EnvConfig
    from uav_mujoco.env.shield import flown_points

    limits = EnvConfig(action_mode="continuous", command_speed=2.5).velocity_limits
    rng = np.random.default_rng(0)
    u, v = rng.uniform(-1, 1, (64, 3)), rng.uniform(-2.5, 2.5, (64, 3))
    offset = rng.uniform(-0.5, 0.5, (64, 3))
    substeps = int(round(limits.period / limits.timestep))
    expected = np.clip(offset + flown_points(u, v, limits)[:, substeps - 1] / limits.voxel, -1, 1)
    obs = {"offset": torch.tensor(offset), "velocity": torch.tensor(v)}
    got = servo_end(obs, torch.tensor(u), asdict(limits)).numpy()
    np.testing.assert_allclose(got, expected, atol=1e-9)
    # flying at full speed toward +x, a command back still ends the step further along +x than offset - reach
    still = servo_end(
        {"offset": torch.zeros(1, 3), "velocity": torch.tensor([[2.5, 0.0, 0.0]])},
        torch.tensor([[-1.0, 0, 0]]),
        asdict(limits),
    )
    assert float(still[0, 0]) > -0.5


def test_the_sphere_shape_is_the_models_and_is_refused_without_continuous_commands():
    from uav_mujoco.agents.factory import hyperparameters

    changes = {"action_mode": "continuous", "env": {"observe_offset": True}}
    preset = penalised_preset(hyperparameters={"occupancy_sphere": 0.2}, **changes)
    assert preset.occupancy_sphere_voxels == pytest.approx(0.4)
    assert hyperparameters(preset)["occupancy_sphere"] == pytest.approx(0.4)
    assert "occupancy_sphere" not in hyperparameters(penalised_preset())
    with pytest.raises(ConfigError, match="occupancy_sphere=0.2 shapes the occupancy penalty"):
        penalised_preset(hyperparameters={"occupancy_sphere": 0.2})


@pytest.mark.parametrize(
    "changes, message",
    [
        ({"hyperparameters": {"occupancy_penalty": -1.0}}, "hyperparameters.occupancy_penalty=-1.0 is invalid"),
        ({"hyperparameters": {"occupancy_sphere": -0.1}}, "hyperparameters.occupancy_sphere=-0.1 is invalid"),
        ({"hyperparameters": {"occupancy_servo": 2}}, "hyperparameters.occupancy_servo=2 is invalid: must be 0 or 1"),
        ({"hyperparameters": {"occupancy_servo": 1}}, "occupancy_servo=1 needs hyperparameters.occupancy_penalty > 0"),
        ({"action_mode": "continuous"}, "with action_mode 'continuous' needs env.observe_offset = true"),
        ({"env": {"waypoint_origin": "position", "waypoint_snap": False}}, "waypoint_origin='position'"),
        ({"map_channels": ["visited"]}, "needs the 'occupancy' map channel; map_channels=['visited']"),
        ({"policy": {"share_extractor": True}}, "invalid with policy.share_extractor = true"),
    ],
)
def test_occupancy_penalty_is_refused_where_it_cannot_read_the_moves_target(changes, message):
    with pytest.raises(ConfigError, match=message.replace("[", r"\[").replace("]", r"\]").replace("(", r"\(")):
        penalised_preset(**changes)


def test_dqn_and_ppo_presets_have_no_occupancy_penalty():
    for algorithm in ("ppo", "dqn"):
        with pytest.raises(ConfigError, match="override hyperparameters key 'occupancy_penalty' is invalid"):
            AgentPreset.load(algorithm).with_changes({"hyperparameters": {"occupancy_penalty": 1.0}})
