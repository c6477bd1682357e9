"""Parameter sharing: a multi-UAV arena as an SB3 VecEnv whose slots are the UAVs."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from stable_baselines3 import DQN  # noqa: E402

from uav_mujoco.agents.swarm_vec_env import SwarmVecEnv  # noqa: E402
from uav_mujoco.env.actions import direction_index  # noqa: E402
from uav_mujoco.multi import MultiUavEnv  # noqa: E402

HOVER, RIGHT = direction_index((0, 0, 0)), direction_index((1, 0, 0))


def test_each_slot_is_a_uav_and_an_ended_slot_restarts_at_once():
    venv = SwarmVecEnv(MultiUavEnv(permutation="perm3", n_uavs=3, algorithm="dqn"), seed=4, layout_steps=1000)
    obs = venv.reset()
    assert venv.num_envs == 3 and obs["map"].shape == (3, 1, 15, 15, 15) and obs["goal"].shape == (3, 3)
    env = venv.env
    env.place_uav(1, env.episodes[1].goal - [0.5, 0.0, 0.0])
    obs, rewards, dones, infos = venv.step(np.array([HOVER, RIGHT, HOVER]))
    assert dones.tolist() == [False, True, False] and infos[1]["is_success"]
    assert infos[1]["TimeLimit.truncated"] is False
    assert np.allclose(infos[1]["terminal_observation"]["goal"], 0.0, atol=0.3)  # its last, at the goal
    assert np.linalg.norm(obs["goal"][1]) > 1.0 and env.agents.count("uav_1") == 1  # a new episode at once
    assert rewards.dtype == np.float32 and rewards[1] > rewards[0]


def test_the_arena_is_drawn_anew_every_layout_steps_truncating_every_slot():
    venv = SwarmVecEnv(MultiUavEnv(permutation="perm3", n_uavs=2, algorithm="dqn"), seed=4, layout_steps=3)
    venv.reset()
    layout = venv.env.scene.layout
    for step in range(3):
        _, _, dones, infos = venv.step(np.array([HOVER, HOVER]))
    assert dones.all() and all(info["TimeLimit.truncated"] for info in infos)
    assert venv.env.scene.layout != layout and all(s == 0 for s in venv.env.task.steps)


def test_one_unchanged_sb3_model_learns_from_every_uav():
    venv = SwarmVecEnv(MultiUavEnv(permutation="perm3", n_uavs=4, algorithm="dqn"), seed=0)
    model = DQN("MultiInputPolicy", venv, learning_starts=20, buffer_size=500, batch_size=16, seed=0, device="cpu")
    model.learn(80)
    assert model.num_timesteps == 80 and model.replay_buffer.size() == 20  # 20 steps x 4 UAV slots
    # every UAV's own transitions are in its slot: the first stored observation of each slot is that UAV's
    # first observation (an arena of the same seed, reset again), and the UAVs' goals differ
    first = SwarmVecEnv(MultiUavEnv(permutation="perm3", n_uavs=4, algorithm="dqn"), seed=0).reset()
    stored = model.replay_buffer.observations
    np.testing.assert_array_equal(stored["goal"][0], first["goal"])
    np.testing.assert_array_equal(stored["map"][0], first["map"])
    assert len({tuple(g) for g in first["goal"]}) == 4
    assert all(np.abs(stored["goal"][:20, i]).sum() > 0 for i in range(4))
