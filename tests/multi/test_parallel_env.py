"""The multi-UAV env: PettingZoo's API, one UAV = the single-UAV env, starts and goals, who ends when."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from pettingzoo.test import parallel_api_test

from uav_mujoco.env.actions import direction_index
from uav_mujoco.env.nav_env import make_env
from uav_mujoco.errors import ConfigError
from uav_mujoco.multi import env as aec_env
from uav_mujoco.multi import parallel_env

RIGHT, LEFT, HOVER = direction_index((1, 0, 0)), direction_index((-1, 0, 0)), direction_index((0, 0, 0))


@pytest.mark.parametrize("n_uavs", [1, 4, 16])
def test_parallel_api_test_passes(n_uavs):
    parallel_api_test(parallel_env("perm6" if n_uavs < 16 else "perm3", n_uavs=n_uavs, algorithm="dqn"), num_cycles=40)


def test_aec_form_steps_every_agent():
    env = aec_env("perm3", n_uavs=3, algorithm="dqn")
    env.reset(seed=2)
    acted = set()
    for agent in itertools.islice(env.agent_iter(), 9):
        _, _, terminated, truncated, _ = env.last()
        env.step(None if terminated or truncated else HOVER)
        acted.add(agent)
    assert acted == {"uav_0", "uav_1", "uav_2"}


@pytest.mark.parametrize(("algorithm", "seed"), [("dqn", 3), ("dqn", 11), ("ddpg", 5)])
def test_one_uav_flies_the_single_uav_episode_of_the_same_seed(algorithm, seed):
    single, multi = make_env("perm6", algorithm=algorithm), parallel_env("perm6", n_uavs=1, algorithm=algorithm)
    a, _ = single.reset(seed=seed)
    b, _ = multi.reset(seed=seed)
    assert all(np.array_equal(a[k], b["uav_0"][k]) for k in a)
    rng = np.random.default_rng(seed)
    for _ in range(200):
        action = int(rng.integers(27)) if algorithm == "dqn" else rng.uniform(-1, 1, 3).astype(np.float32)
        obs, reward, terminated, truncated, info = single.step(action)
        m_obs, m_reward, m_terminated, m_truncated, m_info = multi.step({"uav_0": action})
        assert all(np.array_equal(obs[k], m_obs["uav_0"][k]) for k in obs)
        assert (reward, terminated, truncated) == (m_reward["uav_0"], m_terminated["uav_0"], m_truncated["uav_0"])
        assert info["collision"] == m_info["uav_0"]["collision"]
        if terminated or truncated:
            break
    assert multi.agents == []


def test_starts_and_goals_keep_their_spacing_and_the_same_seed_draws_the_same_episodes():
    env = parallel_env("perm6", n_uavs=8, algorithm="dqn")
    for seed in range(3):
        env.reset(seed=seed)
        points = np.array([p for e in env.episodes for p in (e.start, e.goal)])
        gaps = np.linalg.norm(points[:, None] - points[None], axis=2)[np.triu_indices(len(points), 1)]
        assert gaps.min() >= env.config.scene.uav_spacing - 1e-9
        assert all(e.path for e in env.episodes)  # every UAV's goal is reachable
    again = parallel_env("perm6", n_uavs=8, algorithm="dqn")
    again.reset(seed=2)
    assert all(np.array_equal(a.start, b.start) for a, b in zip(env.episodes, again.episodes))


def test_the_other_uavs_are_occupied_in_a_uavs_map():
    env = parallel_env("perm1", n_uavs=2, algorithm="dqn")
    env.reset(seed=0)
    centre = np.array([0.25, 0.25, 2.25])
    env.place_uav(0, centre)
    env.place_uav(1, centre + [1.0, 0.0, 0.0])  # two voxels along +x
    n = env.config.map.size // 2
    window = env.occupancy_window("uav_0")
    assert window[n + 2, n, n] == 1 and window[n, n, n] == 0
    assert env.occupancy_window("uav_1")[n - 2, n, n] == 1


def facing_uavs(n_uavs: int):
    """An empty arena with UAV 0 a metre left of UAV 1 (and UAV 2, if any, two metres aside)."""
    env = parallel_env("perm1", n_uavs=n_uavs, algorithm="dqn")
    env.reset(seed=0)
    centre = np.array([0.25, 0.25, 2.25])
    for i, offset in enumerate(([0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 2.0, 0.0])[:n_uavs]):
        env.place_uav(i, centre + offset)
    return env


def test_a_uav_uav_collision_ends_both_and_takes_them_out_of_the_arena():
    env = facing_uavs(3)
    _, rewards, terminated, truncated, infos = env.step({"uav_0": RIGHT, "uav_1": LEFT, "uav_2": HOVER})
    assert infos["uav_0"]["collision"] == infos["uav_1"]["collision"] == "uav"
    assert terminated["uav_0"] and terminated["uav_1"] and not terminated["uav_2"]
    assert rewards["uav_0"] < 0 and env.agents == ["uav_2"]
    assert env.outcomes[:2] == ["uav", "uav"]
    half = np.asarray(env.config.scene.arena_size) / 2
    assert env.position(0)[2] < 0 and abs(env.position(1)[0]) > half[0]  # parked outside the arena
    n = env.config.map.size // 2
    assert env.occupancy_window("uav_2")[n, n - 4 : n, n].sum() == 0  # and out of the others' maps


def test_an_arrived_uav_hovers_at_its_goal_as_an_obstacle():
    env = parallel_env("perm1", n_uavs=2, algorithm="dqn")
    env.reset(seed=4)
    goal = env.episodes[0].goal
    env.place_uav(0, goal - [0.5, 0.0, 0.0])
    env.place_uav(1, goal - [1.5, 0.0, 0.0])
    _, _, terminated, _, infos = env.step({"uav_0": RIGHT, "uav_1": HOVER})
    assert infos["uav_0"]["is_success"] and terminated["uav_0"] and env.agents == ["uav_1"]
    for _ in range(3):
        env.step({"uav_1": HOVER})
    assert np.linalg.norm(env.position(0) - goal) < 0.05
    n = env.config.map.size // 2
    assert env.occupancy_window("uav_1")[n + 3, n, n] == 1
    for _ in range(3):  # 1.5 m to the arrived UAV: the third move hits it
        _, _, terminated, _, infos = env.step({"uav_1": RIGHT})
    assert infos["uav_1"]["collision"] == "uav" and env.outcomes == ["success", "uav"]


def test_bad_uav_counts_are_config_errors_naming_the_field_before_any_scene_is_built():
    with pytest.raises(ConfigError, match=r"n_uavs=0 is invalid: must be an integer >= 1 and <= 64"):
        parallel_env("perm6", n_uavs=0)
    with pytest.raises(ConfigError, match=r"n_uavs=65"):
        parallel_env("perm6", n_uavs=65)
    with pytest.raises(ConfigError, match=r"n_uavs=30 is invalid: at most 25 UAVs' starts and goals fit 2 m apart"):
        parallel_env("perm6", n_uavs=30, uav_spacing=2.0)
    with pytest.raises(ValueError, match=r"actions has no entry for \['uav_1'\]"):
        env = parallel_env("perm1", n_uavs=2)
        env.reset(seed=0)
        env.step({"uav_0": HOVER})


def test_an_ended_uav_respawns_apart_from_the_others_and_flies_again():
    env = parallel_env("perm6", n_uavs=4, algorithm="dqn")
    env.reset(seed=6)
    centre = env.episodes[0].goal
    env.place_uav(0, centre - [0.5, 0.0, 0.0])
    _, _, terminated, _, infos = env.step(dict.fromkeys(env.agents, HOVER) | {"uav_0": RIGHT})
    assert terminated["uav_0"] and "uav_0" not in env.agents
    with pytest.raises(ValueError, match="uav_1.*still flying"):
        env.respawn("uav_1")
    obs, info = env.respawn("uav_0")
    assert "uav_0" in env.agents and info["steps"] == 0 and info["path_length"] == 0.0
    others = [p for j in (1, 2, 3) for p in (env.position(j), env.episodes[j].goal)]
    start, goal = env.position(0), env.episodes[0].goal
    assert min(np.linalg.norm(np.array(others) - start, axis=1)) >= env.config.scene.uav_spacing - 1e-9
    assert np.allclose(obs["goal"], goal - start, atol=1e-5) and env.outcomes[0] == "flying"
    _, _, _, _, infos = env.step(dict.fromkeys(env.agents, HOVER))
    assert infos["uav_0"]["steps"] == 1 and infos["uav_1"]["steps"] == 2


def test_an_exported_multi_uav_scene_loads_and_steps_cleanly_with_actuators_named_by_index(tmp_path):
    import mujoco

    from uav_mujoco.export import main as export_main

    assert export_main(["--permutation", "perm6", "--uavs", "4", "--seed", "2", "--out", str(tmp_path)]) == 0
    model = mujoco.MjModel.from_xml_path(str(tmp_path / "scene.xml"))
    names = [model.actuator(i).name for i in range(model.nu)]
    assert names == ["uav_vx", "uav_vy", "uav_vz"] + [f"uav_{i}_v{a}" for i in (1, 2, 3) for a in "xyz"]
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    mujoco.mj_forward(model, data)
    bodies = [model.body("uav" if i == 0 else f"uav_{i}").id for i in range(4)]
    starts = data.xpos[bodies]
    gaps = np.linalg.norm(starts[:, None] - starts[None], axis=2)[np.triu_indices(4, 1)]
    assert gaps.min() >= 1.0 and np.all(np.abs(starts[:, :2]) < 5.0)  # inside the arena, apart
    while data.time < 1.0:
        mujoco.mj_step(model, data)
    assert not any(w.number for w in data.warning) and data.ncon == 0


def test_an_exported_multi_uav_scene_loads_and_steps_in_dm_control_without_warnings(tmp_path):
    import warnings

    from dm_control import mjcf
    from dm_control import mujoco as dm_mujoco

    from uav_mujoco.export import main as export_main

    assert export_main(["--permutation", "perm6", "--uavs", "4", "--seed", "3", "--out", str(tmp_path)]) == 0
    path = str(tmp_path / "scene.xml")
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # any Python warning while parsing, compiling or stepping fails
        root = mjcf.from_path(path)  # PyMJCF's schema check of every element and attribute
        for physics in (mjcf.Physics.from_mjcf_model(root), dm_mujoco.Physics.from_xml_path(path)):
            physics.reset(keyframe_id=0)
            for _ in range(100):
                physics.step()
            assert not any(int(w.number) for w in physics.data.warning)
            assert physics.model.nu == 12
    names = [a.name for a in root.find_all("actuator")]
    assert names == ["uav_vx", "uav_vy", "uav_vz"] + [f"uav_{i}_v{a}" for i in (1, 2, 3) for a in "xyz"]


def test_the_proximity_cost_counts_another_uav_beside_a_uav():
    from uav_mujoco import RewardConfig

    env = parallel_env(permutation="perm1", n_uavs=2, reward=RewardConfig(proximity=-1.0))
    env.reset(seed=0)
    _, _, _, _, infos = env.step(dict.fromkeys(env.agents, HOVER))
    assert infos["uav_0"]["reward_proximity"] == 0.0  # starts are uav_spacing (2 voxels) apart or more
    env.place_uav(1, env.position(0) + np.array([0.5, 0.0, 0.0]))  # one voxel beside UAV 0
    _, _, _, _, infos = env.step(dict.fromkeys(env.agents, HOVER))
    assert infos["uav_0"]["reward_proximity"] < 0.0 and infos["uav_1"]["reward_proximity"] < 0.0


def test_a_parked_uav_stays_parked_while_the_others_fly_on():
    # the two UAVs collide as the last flyers of their step; one is respawned and flies on: the parked one
    # keeps no velocity command, so it cannot drift back toward the arena
    env = facing_uavs(2)
    env.step({"uav_0": RIGHT, "uav_1": LEFT})
    assert env.agents == [] and env.outcomes == ["uav", "uav"]
    parked = env.position(1)
    env.respawn("uav_0")
    for _ in range(5):
        env.step({"uav_0": HOVER})
    assert np.allclose(env.position(1), parked)
