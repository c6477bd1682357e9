"""Env fidelity and safety: Eq. 1 moves that land at rest, velocity observation, copies, seeds, strict input."""

from __future__ import annotations

import copy
import pickle
import warnings
from pathlib import Path

import gymnasium as gym
import mujoco
import numpy as np
import pytest

from uav_mujoco import ENV_IDS, ConfigError, EnvConfig, SceneConfig, UavNavEnv, permutation_config
from uav_mujoco.env.actions import DIRECTIONS, HOVER
from uav_mujoco.env.moves import MoveTrajectory
from uav_mujoco.env.rewards import TABLE_I_REWARDS

ASSETS = Path(__file__).resolve().parents[2] / "assets"


def _free(env, index) -> bool:
    grid = env.scene.grid
    return bool(grid.contains_index(index)) and not env.scene.occupied[tuple(index)]


@pytest.mark.parametrize("permutation", ["perm1", "perm2"])
def test_every_discrete_step_lands_on_its_target_voxel_at_rest(permutation):
    """Long random sequences: each non-colliding step ends within 3 cm of P_t + dP's centre, below 0.1 m/s."""
    env = UavNavEnv(permutation=permutation)
    rng = np.random.default_rng(1)
    errors, speeds, steps = [], [], 0
    for episode in range(12):
        env.reset(seed=episode)
        for _ in range(40):
            here = env.scene.grid.index_of(env.position)
            action = int(rng.integers(27))
            target_index = here + DIRECTIONS[action].astype(int)
            if not _free(env, target_index):
                continue  # a move into an occupied voxel ends in a collision, checked elsewhere
            _, _, terminated, _, info = env.step(action)
            if info["collision"] != "none":
                break
            target = env.scene.grid.centre_of(target_index)
            errors.append(np.linalg.norm(env.position - target))
            speeds.append(np.linalg.norm(env.velocity))
            steps += 1
            if terminated:
                break
    assert steps > 300
    assert max(errors) < 0.03, f"largest landing error {max(errors):.3f} m"
    assert max(speeds) < 0.1, f"largest end-of-step speed {max(speeds):.3f} m/s"


def test_a_discrete_step_starting_in_motion_still_lands():
    env = UavNavEnv(permutation="perm1")
    env.reset(seed=0)
    env.place_uav([0.25, 0.25, 2.25], velocity=[1.5, -1.0, 0.5])
    env.step(HOVER)
    assert np.linalg.norm(env.position - [0.25, 0.25, 2.25]) < 0.03
    assert np.linalg.norm(env.velocity) < 0.1


def test_the_move_stays_within_the_force_limit_from_rest():
    uav = SceneConfig().uav
    cfg = EnvConfig()
    trajectory = MoveTrajectory(np.zeros(3), np.zeros(3), np.full(3, 0.5), cfg.move_time)
    peak = max(np.abs(trajectory.at(t)[2]).max() for t in np.linspace(0, cfg.move_time, 200))
    assert peak <= uav.max_acceleration
    end = trajectory.at(cfg.move_time)
    assert np.allclose(end[0], 0.5) and np.allclose(end[1], 0) and np.allclose(end[2], 0)


def test_continuous_mode_keeps_its_period_and_the_velocity_command():
    env = UavNavEnv(permutation="perm1", algorithm="ddpg")
    assert env.config.period == pytest.approx(0.2) and UavNavEnv(permutation="perm1").config.period == 0.4
    env.reset(seed=0)
    env.step(np.array([0.5, 0.0, 0.0]))
    assert env.data.ctrl[0] == pytest.approx(0.5 * env.config.scene.uav.max_speed)


def test_command_speed_scales_the_continuous_action_and_is_checked():
    env = UavNavEnv(permutation="perm1", algorithm="ddpg", command_speed=2.5)
    env.reset(seed=0)
    env.step(np.array([1.0, -0.5, 0.0]))
    assert env.data.ctrl[:2] == pytest.approx([2.5, -1.25])
    assert abs(env.velocity[0] - 2.5) < 0.05  # tracked within the 0.2 s step
    with pytest.raises(ConfigError, match=r"command_speed=5 is invalid: must be <= the UAV's max_speed=4"):
        UavNavEnv(permutation="perm1", algorithm="ddpg", command_speed=5)
    with pytest.raises(ConfigError, match="command_speed=0 is invalid"):
        UavNavEnv(permutation="perm1", algorithm="ddpg", command_speed=0)


def test_waypoint_moves_land_at_rest_on_p_plus_u_voxels():
    env = UavNavEnv(permutation="perm1", action_mode="waypoint")
    assert env.config.period == pytest.approx(0.4) and env.action_space.shape == (3,)
    env.reset(seed=0)
    rng = np.random.default_rng(3)
    worst_error = worst_speed = 0.0
    for _ in range(60):
        u = rng.uniform(-1.2, 1.2, 3)  # out-of-range components are clipped to [-1, 1]
        before = env.position.copy()
        _, _, terminated, truncated, info = env.step(u)
        if terminated or truncated:
            break
        target = before + np.clip(u, -1, 1) * env.config.scene.voxel_size
        worst_error = max(worst_error, float(np.abs(env.position - target).max()))
        worst_speed = max(worst_speed, float(np.linalg.norm(env.velocity)))
    assert worst_error < 0.03 and worst_speed < 0.1, (worst_error, worst_speed)
    env.reset(seed=1)
    with pytest.raises(ValueError, match="waypoint modes take 3 finite numbers"):
        env.step(np.array([np.nan, 0, 0]))


def test_voxel_origin_waypoints_count_from_the_voxel_centre():
    env = UavNavEnv(permutation="perm1", action_mode="waypoint", waypoint_origin="voxel")
    env.reset(seed=0)
    grid, voxel = env.scene.grid, env.config.scene.voxel_size
    worst_error = 0.0
    for u in ([0.4, 0.0, 0.0], [0.0, -0.3, 0.2], [0.0, 0.0, 0.0], [1.0, 1.0, 0.0], [-0.45, 0.0, 0.0]):
        start = grid.centre_of(grid.index_of(env.position))
        _, _, terminated, truncated, _ = env.step(np.array(u))
        assert not (terminated or truncated)
        worst_error = max(worst_error, float(np.abs(env.position - (start + np.array(u) * voxel)).max()))
    assert worst_error < 0.03, worst_error
    # after an off-centre move, hovering (u = 0) re-centres on the voxel: the position origin would stay put
    env.step(np.array([0.3, 0.0, 0.0]))
    off = env.position.copy()
    env.step(np.zeros(3))
    assert np.abs(env.position - grid.centre_of(grid.index_of(off))).max() < 0.03
    with pytest.raises(ConfigError, match="waypoint_origin='centre' is invalid"):
        UavNavEnv(permutation="perm1", action_mode="waypoint", waypoint_origin="centre")


def test_snapped_waypoints_land_on_the_rounded_neighbour_centre():
    env = UavNavEnv(permutation="perm1", action_mode="waypoint", waypoint_origin="voxel", waypoint_snap=True)
    env.reset(seed=0)
    grid = env.scene.grid
    for u, move in (([0.4, 0.0, 0.0], [0, 0, 0]), ([0.6, -0.7, 0.2], [1, -1, 0]), ([-0.51, 0.0, 0.49], [-1, 0, 0])):
        start = grid.index_of(env.position)
        _, _, terminated, truncated, info = env.step(np.array(u))
        assert not (terminated or truncated)
        assert np.abs(env.position - grid.centre_of(start + np.array(move))).max() < 0.03
        assert info["reward_step"] == pytest.approx(env.config.reward.step * np.linalg.norm(move))
    with pytest.raises(ConfigError, match="waypoint_snap=True is invalid: needs waypoint_origin='voxel'"):
        UavNavEnv(permutation="perm1", action_mode="waypoint", waypoint_snap=True)


@pytest.mark.parametrize(
    "mode, overrides",
    [
        ("waypoint", {}),
        ("waypoint", {"waypoint_origin": "voxel"}),
        ("waypoint", {"waypoint_origin": "voxel", "waypoint_snap": True}),
        ("continuous", {"command_speed": 2.5}),
    ],
)
def test_the_astar_follower_flies_every_box_mode(mode, overrides):
    from uav_mujoco.env.baselines import make_baseline
    from uav_mujoco.env.policies import fly_episode

    env = gym.wrappers.TimeLimit(UavNavEnv(permutation="perm2", action_mode=mode, **overrides), 100)
    follower = make_baseline("astar", env)
    wins = sum(fly_episode(env, follower, seed, follower.reset)[0]["is_success"] for seed in range(10))
    assert wins >= 9


def test_offset_observation_locates_the_uav_inside_its_voxel():
    assert "offset" not in UavNavEnv(permutation="perm1").observation_space.spaces
    env = UavNavEnv(permutation="perm2", algorithm="ddpg", observe_offset=True)
    obs, _ = env.reset(seed=1)
    assert np.allclose(obs["offset"], 0)  # episodes start at a voxel centre
    rng = np.random.default_rng(0)
    for _ in range(20):
        obs, _, terminated, truncated, _ = env.step(rng.uniform(-0.4, 0.4, 3))
        assert obs in env.observation_space
        voxel = env.scene.grid.voxel
        centre = env.position - obs["offset"] * voxel  # the map's centre voxel, from the offset alone
        assert np.allclose((centre - env.scene.grid.lo) / voxel % 1.0, 0.5, atol=1e-4)
        assert np.all(np.abs(obs["offset"]) <= 0.5)
        if terminated or truncated:
            break
    with pytest.raises(ConfigError, match="observe_offset=1 is invalid: must be True or False"):
        UavNavEnv(permutation="perm1", observe_offset=1)


def test_the_map_is_centred_on_the_voxel_the_offset_is_measured_in():
    """After every step the body poses the sensor builds the map from are the UAV's qpos, not the last
    physics step's start (a velocity command moves the UAV about 5 cm a physics step: before the poses were
    brought up to date, about a fifth of steps had the map one voxel off the offset's)."""
    env = UavNavEnv(permutation="perm2", algorithm="ddpg", observe_offset=True)
    env.reset(seed=3)
    rng = np.random.default_rng(1)
    crossings = 0
    for _ in range(60):
        before = env.sensor.centre_index(env.position)
        obs, _, terminated, truncated, _ = env.step(rng.uniform(-1.0, 1.0, 3))
        now = env.sensor.centre_index(env.position)
        crossings += int(np.any(now != before))
        assert np.allclose(env.data.xpos[env.sensor.uav_body], env.position)
        window_centre = env.scene.grid.centre_of(env.sensor.centre_index(env.data.xpos[env.sensor.uav_body]))
        assert np.allclose(window_centre + obs["offset"] * env.scene.grid.voxel, env.position, atol=1e-5)
        if terminated or truncated:
            env.reset(seed=4)
    assert crossings >= 10  # the steps did cross voxel faces, where the two used to part


def test_velocity_observation_is_optional():
    assert "velocity" not in UavNavEnv(permutation="perm1").observation_space.spaces
    env = UavNavEnv(permutation="perm1", action_mode="continuous", observe_velocity=True)
    obs, _ = env.reset(seed=0)
    assert obs["velocity"].dtype == np.float32 and np.allclose(obs["velocity"], 0)
    obs, *_ = env.step(np.array([1.0, 0.0, 0.0]))
    assert obs in env.observation_space
    assert obs["velocity"][0] > 1.0 and np.allclose(obs["velocity"], env.velocity, atol=1e-6)


@pytest.mark.parametrize("permutation", ["perm1", "perm4"])
def test_envs_copy_and_pickle_at_any_point_and_step_on_identically(permutation):
    env = UavNavEnv(permutation=permutation)
    copies = [copy.deepcopy(env), pickle.loads(pickle.dumps(env))]  # before reset
    env.reset(seed=5)
    for c in copies:
        c.reset(seed=5)
    env.step(HOVER)
    for c in copies:
        c.step(HOVER)
    copies += [copy.deepcopy(env), pickle.loads(pickle.dumps(env))]  # mid-episode
    rng = np.random.default_rng(0)
    for _ in range(8):
        action = int(rng.integers(27))
        expected = env.step(action)
        for c in copies:
            got = c.step(action)
            assert np.array_equal(got[0]["map"], expected[0]["map"])
            assert np.array_equal(got[0]["goal"], expected[0]["goal"])
            assert got[1:4] == expected[1:4]
        if expected[2]:
            break


def test_async_vector_env_with_spawn_start():
    envs = gym.vector.AsyncVectorEnv([lambda: UavNavEnv(permutation="perm2")] * 2, context="spawn")
    try:
        obs, _ = envs.reset(seed=[0, 1])
        assert obs["map"].shape[0] == 2
        envs.step(np.array([HOVER, HOVER]))
    finally:
        envs.close()


@pytest.mark.parametrize("name", sorted(ENV_IDS))
def test_same_seed_same_episode_whatever_the_history(name):
    used = gym.make(ENV_IDS[name])
    used.reset(seed=123)
    used.reset(seed=7)
    used.step(HOVER)
    fresh = gym.make(ENV_IDS[name])
    a, info_a = used.reset(seed=42)
    b, info_b = fresh.reset(seed=42)
    assert np.array_equal(a["map"], b["map"]) and np.array_equal(a["goal"], b["goal"])
    assert np.array_equal(used.unwrapped.position, fresh.unwrapped.position)
    assert info_a["optimal_path_length"] == info_b["optimal_path_length"]


def test_step_after_the_end_raises():
    env = UavNavEnv(permutation="perm1")
    env.reset(seed=0)
    env.place_uav(env.episode.goal)  # at the goal: the next step succeeds
    _, _, terminated, _, info = env.step(HOVER)
    assert terminated and info["is_success"]
    with pytest.raises(RuntimeError, match="after the episode terminated.*reset"):
        env.step(HOVER)
    env.reset(seed=1)
    env.step(HOVER)


@pytest.mark.parametrize(
    "action", [True, np.bool_(False), "22", [[22]], 3.0, np.float32(4), None, 27, -1, np.array([1, 2]), np.array([[3]])]
)
def test_bad_discrete_actions_are_refused(action):
    env = UavNavEnv(permutation="perm1")
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"action=.* is invalid: .*integer in \[0, 26\]"):
        env.step(action)


@pytest.mark.parametrize("action", [3, np.int64(22), np.array(22), np.array([22], dtype=np.int32)])
def test_integer_discrete_actions_are_taken(action):
    """Every integer form of an action flies the move of the plain int (a = 9(dx+1) + 3(dy+1) + (dz+1))."""
    index = int(np.asarray(action).reshape(-1)[0])
    delta = np.array([index // 9, index // 3 % 3, index % 3]) - 1
    env = UavNavEnv(permutation="perm1")
    env.reset(seed=0)
    start = env.position.copy()
    _, _, terminated, _, info = env.step(action)
    assert not terminated and info["steps"] == 1
    np.testing.assert_allclose(env.position - start, delta * env.scene.grid.voxel, atol=0.03)


@pytest.mark.parametrize("action", ["abc", None, [True, False, True], [1.0, 2.0], [np.nan, 0, 0], {"a": 1}])
def test_bad_continuous_actions_are_refused(action):
    env = UavNavEnv(permutation="perm1", action_mode="continuous")
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"action=.* is invalid: .*3 finite numbers"):
        env.step(action)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(arena_size=(1000.0, 1000.0, 100.0)), r"SceneConfig\.arena_size=.*voxels; at most 1,000,000"),
        (dict(voxel_size=0.01), r"SceneConfig\.voxel_size=0.01 is invalid: must be >= 0.05"),
        (dict(timestep=1e-5), r"SceneConfig\.timestep=1e-05 is invalid: must be in \[0.001, 0.05\]"),
    ],
)
def test_lattice_and_timestep_are_bounded_before_allocation(kwargs, message):
    with pytest.raises(ConfigError, match=message):
        SceneConfig(**kwargs)


def test_too_many_substeps_are_refused():
    with pytest.raises(ConfigError, match=r"EnvConfig\.control_period=4.0 is invalid: needs 4000 physics steps"):
        EnvConfig(scene=SceneConfig(timestep=0.001), control_period=4.0)


@pytest.mark.parametrize("algorithm, mode", [("ppo", "discrete"), ("dqn", "discrete"), ("ddpg", "continuous")])
def test_an_algorithm_sets_table_one_reward_and_the_action_space(algorithm, mode):
    env = gym.make(ENV_IDS["perm2"], algorithm=algorithm)
    assert env.unwrapped.config.reward == TABLE_I_REWARDS[algorithm]
    assert env.unwrapped.config.action_mode == mode
    expected = gym.spaces.Discrete(27) if mode == "discrete" else gym.spaces.Box(-1, 1, (3,), np.float32)
    assert env.action_space == expected
    assert permutation_config("perm2", algorithm="ddpg", reward="dqn").reward == TABLE_I_REWARDS["dqn"]
    with pytest.raises(ConfigError, match=r"algorithm='sac' is invalid: must be one of ppo, dqn, ddpg"):
        gym.make(ENV_IDS["perm2"], algorithm="sac")


def test_the_older_keyword_preset_still_names_the_algorithm_with_a_warning():
    with pytest.warns(DeprecationWarning, match="preset= is now algorithm="):
        env = gym.make(ENV_IDS["perm2"], preset="ddpg")
    assert env.unwrapped.config.action_mode == "continuous"
    with pytest.raises(ValueError, match="not both"), pytest.warns(DeprecationWarning):
        permutation_config("perm2", algorithm="dqn", preset="ddpg")


def _fly_in_host(model, name_prefix: str) -> None:
    data = mujoco.MjData(model)
    key = model.key(f"{name_prefix}hover").id
    mujoco.mj_resetDataKeyframe(model, data, key)
    assert data.qpos[2] == pytest.approx(1.0)
    data.ctrl[:] = [1.0, 0.0, 0.0]
    for _ in range(50):  # 1 s at 20 ms
        mujoco.mj_step(model, data)
    assert data.qvel[0] == pytest.approx(1.0, abs=1e-2) and data.qpos[0] > 0.8
    assert abs(data.qpos[2] - 1.0) < 1e-3 and not data.warning.number.any()


def test_uav_model_can_be_included_from_another_folder(tmp_path):
    host = tmp_path / "world.xml"
    host.write_text(f'''<mujoco><option timestep="0.02" integrator="implicitfast"/>
      <worldbody><geom name="ground" type="plane" size="5 5 0.1" pos="0 0 -1"/></worldbody>
      <include file="{ASSETS / "uav" / "uav.xml"}"/></mujoco>''')
    model = mujoco.MjModel.from_xml_path(str(host))
    _fly_in_host(model, "")


def test_uav_model_attaches_without_warnings():
    host = mujoco.MjSpec.from_string(
        '<mujoco><worldbody><geom type="plane" size="5 5 0.1" pos="0 0 -1"/></worldbody></mujoco>'
    )
    host.option.timestep = 0.02
    host.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    uav = mujoco.MjSpec.from_file(str(ASSETS / "uav" / "uav.xml"))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        host.worldbody.add_frame(pos=[0, 0, 0]).attach_body(uav.body("uav"), "uav1-", "")
        model = host.compile()
    _fly_in_host(model, "uav1-")
