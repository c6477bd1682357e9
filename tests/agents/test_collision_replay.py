"""Known-rule collision transitions in replay batches: what they claim, how often the env agrees, checks."""

from __future__ import annotations

import copy

import numpy as np
import pytest

torch = pytest.importorskip("torch")
from stable_baselines3.common.buffers import DictReplayBuffer  # noqa: E402

from uav_mujoco import UavNavEnv  # noqa: E402
from uav_mujoco.agents.preset import AgentPreset  # noqa: E402
from uav_mujoco.agents.terms.collision_replay import CollisionReplayBuffer, occupied_neighbours, waypoint_into  # noqa: E402
from uav_mujoco.env.actions import DIRECTIONS, HOVER, direction_index  # noqa: E402
from uav_mujoco.errors import ConfigError  # noqa: E402

WAYPOINT = {"action_mode": "waypoint", "env": {"waypoint_origin": "voxel"}}


def test_neighbour_block_follows_the_move_index_order():
    maps = torch.zeros((1, 2, 15, 15, 15), dtype=torch.uint8)
    maps[0, 1, 8, 6, 7] = 1  # channel 1, neighbour (+1, -1, 0)
    maps[0, 1, 7, 7, 7] = 1  # the UAV's own voxel never counts
    found = occupied_neighbours(maps, 1)[0]
    assert torch.nonzero(found).flatten().tolist() == [9 * 2 + 3 * 0 + 1] and not found[HOVER]
    assert not occupied_neighbours(maps, 0).any()


def test_waypoint_actions_target_the_inside_of_the_neighbour():
    directions = torch.as_tensor(DIRECTIONS, dtype=torch.float32).repeat(40, 1)
    u = waypoint_into(directions, 0.05)
    assert u.abs().max() <= 1.0
    # the target, counted from the voxel centre in voxels, rounds to the neighbour on every axis
    assert torch.equal(torch.round(u), directions)
    assert (u - directions).abs().max() <= 0.45 + 1e-6


@pytest.mark.parametrize("mode, low", [("waypoint", 0.6), ("discrete", 0.7)])
def test_the_rule_holds_for_most_flown_moves_into_occupied_voxels(mode, low):
    """Fly every claimed collision from a few perm-2 states: most collide (the claim is conservative)."""
    overrides = {"action_mode": "waypoint", "waypoint_origin": "voxel"} if mode == "waypoint" else {}
    env = UavNavEnv(permutation="perm2", **overrides)
    collided = tried = 0
    rng = np.random.default_rng(0)
    for seed in range(12):
        obs, _ = env.reset(seed=seed)
        for _ in range(6):  # starts keep 0.5 m from obstacles: walk a few free moves first
            neighbours = occupied_neighbours(torch.as_tensor(obs["map"][None]), 0)[0]
            for index in torch.nonzero(neighbours).flatten().tolist():
                trial = copy.deepcopy(env)
                direction = torch.as_tensor(DIRECTIONS[index], dtype=torch.float32)[None]
                action = waypoint_into(direction, 0.05)[0].numpy() if mode == "waypoint" else index
                _, _, _, _, info = trial.step(action)
                collided += info["collision"] != "none"
                tried += 1
            free = [i for i in range(27) if not neighbours[i] and i != HOVER]
            move = int(rng.choice(free))
            obs, _, terminated, truncated, _ = env.step(DIRECTIONS[move] if mode == "waypoint" else move)
            if terminated or truncated:
                break
    assert tried > 60
    assert collided / tried >= low, (collided, tried)


def _model(preset, steps=300):
    from uav_mujoco.agents.factory import build_model, make_vec_env

    venv = make_vec_env("perm2", preset, 0)
    model = build_model(preset, venv, 0)
    model.learn(total_timesteps=steps)
    return model, venv


@pytest.mark.parametrize("algorithm", ["ddpg", "dqn"])
def test_batches_hold_the_share_of_collisions_with_the_preset_reward(algorithm):
    tiny = {"learning_starts": 1000, "batch_size": 16, "buffer_size": 1000}
    changes = {"collision_replay": 0.5, "hyperparameters": tiny, "reward_scales": {"time": -0.5}}
    if algorithm == "ddpg":
        changes.update(WAYPOINT)
    preset = AgentPreset.load(algorithm, "tuned").with_changes(changes)
    model, venv = _model(preset)
    buffer = model.replay_buffer
    assert isinstance(buffer, CollisionReplayBuffer)
    torch.manual_seed(0)
    rows = np.arange(200)
    plain = DictReplayBuffer._get_samples(buffer, rows)
    batch = buffer._get_samples(rows)
    neighbours = occupied_neighbours(batch.observations["map"], 0)
    candidates = int(neighbours.any(dim=1).sum())
    synthetic = (batch.rewards != plain.rewards).flatten()
    assert candidates >= 20 and int(synthetic.sum()) == min(candidates, 100)  # half of 200 where they exist
    assert (batch.dones[synthetic] == 1).all() and torch.equal(batch.rewards[~synthetic], plain.rewards[~synthetic])
    actions = batch.actions[synthetic]
    if algorithm == "dqn":
        moves = actions.flatten().long()
        step = torch.as_tensor(DIRECTIONS, dtype=torch.float32)[moves].norm(dim=1)
    else:
        moves = torch.tensor([direction_index(torch.round(a).tolist()) for a in actions])
        step = actions.norm(dim=1)
    assert neighbours[synthetic].gather(1, moves[:, None]).all()  # each move enters an occupied voxel
    reward = preset.reward_config()
    expected = reward.collision + reward.time + reward.step * step
    assert reward.time == -0.5
    assert torch.allclose(batch.rewards[synthetic].flatten(), expected, atol=1e-5)
    venv.close()


def test_off_by_default_and_refused_where_the_rule_does_not_apply():
    from uav_mujoco.agents.factory import replay_settings

    for algorithm in ("dqn", "ddpg"):
        preset = AgentPreset.load(algorithm, "tuned")
        assert preset.collision_replay == 0.0 and "replay_buffer_class" not in replay_settings(preset)
    for algorithm, changes, message in (
        ("ddpg", {"collision_replay": 0.3}, "needs moves to known voxels: action_mode 'discrete', or 'waypoint'"),
        ("ddpg", {"collision_replay": 0.3, "action_mode": "waypoint"}, "waypoint_origin='position'"),
        ("dqn", {"collision_replay": 1.0}, r"collision_replay=1.0 is invalid: must be a number in \[0, 1\)"),
        ("dqn", {"collision_replay": -0.1}, "collision_replay=-0.1 is invalid"),
        ("dqn", {"collision_replay": 0.2, "map_channels": ["visited"]}, "needs the 'occupancy' map channel"),
    ):
        with pytest.raises(ConfigError, match=message):
            AgentPreset.load(algorithm, "tuned").with_changes(changes)
    with pytest.raises(ConfigError, match="valid keys are"):  # PPO has no such key
        AgentPreset.load("ppo", "tuned").with_changes({"collision_replay": 0.2})
