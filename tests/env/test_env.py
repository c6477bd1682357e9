import warnings

import gymnasium as gym
import mujoco
import numpy as np
import pytest
from flights import STILL_MOVER, facing_a_mover, facing_a_wall
from gymnasium.utils.env_checker import check_env as gym_check_env

from uav_mujoco import ENV_IDS, PERMUTATIONS, UavNavEnv
from uav_mujoco.env.actions import DIRECTIONS, HOVER, direction_index
from uav_mujoco.env.policies import AStarFollower, fly_episode
from uav_mujoco.env.rewards import TABLE_I_REWARDS, TERMS, RewardConfig
from uav_mujoco.env.sensor import MapConfig
from uav_mujoco.errors import ConfigError
from uav_mujoco.scene.config import SceneConfig, UavConfig

TERM_KEYS = [f"reward_{t}" for t in TERMS]
EPISODE_KEYS = ["is_success", "collision", "path_length", "start_goal_distance", "optimal_path_length", "steps"]


def test_ids_are_registered_with_time_limits():
    assert set(ENV_IDS) == {"perm1", "perm2", "perm3", "perm4", "perm5", "perm6", "complex"}
    for name, env_id in ENV_IDS.items():
        assert gym.spec(env_id).max_episode_steps == PERMUTATIONS[name].max_episode_steps


@pytest.mark.parametrize("mode", ["discrete", "continuous"])
def test_gymnasium_check_env_passes_without_warnings(mode):
    env = gym.make(ENV_IDS["perm3"], action_mode=mode).unwrapped
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        gym_check_env(env)
    assert [str(w.message) for w in caught] == []


def test_sb3_check_env_warns_only_about_the_3d_map_shape():
    sb3_checker = pytest.importorskip("stable_baselines3.common.env_checker")
    env = gym.make(ENV_IDS["perm4"]).unwrapped
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        sb3_checker.check_env(env)
    messages = [str(w.message) for w in caught]
    # expected: a (C, 15, 15, 15) map is neither an image nor a vector; the package's Conv3d extractor handles it
    assert messages and all("unconventional shape" in m for m in messages), messages


def _rollout(env_id, seed, steps, **kwargs):
    env = gym.make(env_id, **kwargs)
    obs, info = env.reset(seed=seed)
    env.action_space.seed(seed)
    trace = [(obs, 0.0, info)]
    for _ in range(steps):
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        trace.append((obs, reward, info))
        if terminated or truncated:
            obs, info = env.reset()
            trace.append((obs, 0.0, info))
    env.close()
    return trace


@pytest.mark.parametrize("name", sorted(PERMUTATIONS))
def test_same_seed_same_rollout_over_1000_steps(name):
    a = _rollout(ENV_IDS[name], 3, 1000)
    b = _rollout(ENV_IDS[name], 3, 1000)
    assert len(a) == len(b)
    for (oa, ra, ia), (ob, rb, ib) in zip(a, b):
        np.testing.assert_array_equal(oa["map"], ob["map"])
        np.testing.assert_array_equal(oa["goal"], ob["goal"])
        assert ra == rb and ia == ib
    c = _rollout(ENV_IDS[name], 4, 20)
    assert any(not np.array_equal(x[0]["goal"], y[0]["goal"]) for x, y in zip(a, c))


def test_observations_are_fresh_arrays_and_not_constant():
    env = gym.make(ENV_IDS["perm4"])
    obs, _ = env.reset(seed=0)
    previous = obs
    seen_maps = [obs["map"].copy()]
    for _ in range(10):
        obs, _, terminated, truncated, _ = env.step(env.action_space.sample())
        if terminated or truncated:
            obs, _ = env.reset()
        for key in ("map", "goal"):
            assert not np.shares_memory(obs[key], previous[key])
        seen_maps.append(obs["map"].copy())
        previous = obs
    assert obs in env.observation_space
    assert any(m.any() for m in seen_maps) and not all(m.all() for m in seen_maps)


@pytest.mark.parametrize("preset", sorted(TABLE_I_REWARDS))
def test_reward_is_the_sum_of_the_info_terms(preset):
    env = gym.make(ENV_IDS["perm3"], reward=preset)
    env.reset(seed=1)
    for _ in range(300):
        _, reward, terminated, truncated, info = env.step(env.action_space.sample())
        assert set(TERM_KEYS + EPISODE_KEYS) <= set(info)
        assert reward == pytest.approx(sum(info[k] for k in TERM_KEYS), abs=1e-12)
        if terminated or truncated:
            env.reset()


def test_reward_presets_hold_table_one():
    table = dict(
        revisit=0.0, proximity=0.0, clearance=0.0, idle=0.0
    )  # the terms not in the paper are off in every preset
    assert vars(TABLE_I_REWARDS["dqn"]) == dict(goal=100.0, collision=-30.0, dist=4.0, time=-0.05, step=-0.001, **table)
    assert vars(TABLE_I_REWARDS["ddpg"]) == dict(goal=100.0, collision=-30.0, dist=4.0, time=0.0, step=-0.001, **table)
    assert vars(TABLE_I_REWARDS["ppo"]) == dict(goal=10.0, collision=-10.0, dist=0.1, time=0.0, step=-0.001, **table)


def test_idle_cost_makes_hovering_cost_what_a_straight_move_costs():
    """With idle and step at the same scale: hover and a straight move pay the scale, diagonals their length."""
    env = UavNavEnv(permutation="perm1", reward=RewardConfig(step=-0.4, idle=-0.4))
    paid = {}
    for move in [(0, 0, 0), (1, 0, 0), (0, -1, 1), (1, 1, -1)]:
        env.reset(seed=0)
        _, reward, _, _, info = env.step(direction_index(move))
        assert reward == pytest.approx(sum(info[k] for k in TERM_KEYS), abs=1e-12)
        paid[move] = info["reward_step"] + info["reward_idle"]
    assert paid[(0, 0, 0)] == pytest.approx(-0.4) and paid[(1, 0, 0)] == pytest.approx(-0.4)
    assert paid[(0, -1, 1)] == pytest.approx(-0.4 * np.sqrt(2)) and paid[(1, 1, -1)] == pytest.approx(-0.4 * np.sqrt(3))
    env = UavNavEnv(permutation="perm1", action_mode="continuous", reward=RewardConfig(idle=-1.0))
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.array([0.3, 0.0, -0.4]))  # half a full-speed command
    assert info["reward_idle"] == pytest.approx(-0.5)


def test_revisit_cost_falls_on_steps_that_end_in_an_earlier_voxel():
    """A loop A -> B -> A -> B pays the cost from the third step on; hovering pays it; new voxels do not."""
    reward = RewardConfig(revisit=-1.5)
    env = UavNavEnv(permutation="perm1", reward=reward)
    env.reset(seed=0)
    here = env.scene.grid.index_of(env.position)
    step_to = {d: direction_index(d) for d in [(1, 0, 0), (-1, 0, 0), (0, 1, 0)]}
    assert not env.scene.occupied[tuple(here + [1, 0, 0])] and not env.scene.occupied[tuple(here + [1, 1, 0])]
    paid = []
    for d in [(1, 0, 0), (-1, 0, 0), (1, 0, 0), (0, 1, 0)]:
        _, _, _, _, info = env.step(step_to[d])
        paid.append(info["reward_revisit"])
    _, _, _, _, info = env.step(HOVER)
    paid.append(info["reward_revisit"])
    assert paid == [0.0, -1.5, -1.5, 0.0, -1.5]
    env.reset(seed=0)  # the memory starts afresh
    _, _, _, _, info = env.step(step_to[(1, 0, 0)])
    assert info["reward_revisit"] == 0.0


def test_proximity_cost_counts_the_voxels_around_the_uav_that_a_mover_occupies():
    from flights import STILL_MOVER

    from uav_mujoco import SceneConfig

    env = UavNavEnv(permutation="perm3", scene=SceneConfig(**STILL_MOVER), reward=RewardConfig(proximity=-0.5))
    env.reset(seed=0)
    mover = env.data.mocap_pos[env.scene.mover_mocap[0]].copy()
    far = mover + np.array([3.0, 0, 0]) if mover[0] < 0 else mover - np.array([3.0, 0, 0])
    env.place_uav(far)
    _, _, _, _, info = env.step(HOVER)
    assert info["reward_proximity"] == 0.0  # nothing that moves within one voxel
    env.place_uav(mover + (far - mover) / 3.0 * 0.9)  # 0.9 m from the mover's centre: beside it
    near = env.sensor.dynamic_neighbours(env.data)
    _, reward, _, _, info = env.step(HOVER)
    assert near > 0 and info["reward_proximity"] == -0.5 * env.sensor.dynamic_neighbours(env.data)
    assert info["reward_proximity"] < 0.0
    assert reward == sum(v for k, v in info.items() if k.startswith("reward_"))


def test_clearance_cost_grows_as_the_uav_leaves_its_voxel_centre_toward_a_mapped_wall():
    env = UavNavEnv(permutation="perm2", action_mode="continuous", reward=RewardConfig(clearance=-2.0))
    env.reset(seed=0)
    occupied, grid = env.scene.occupied, env.scene.grid
    free, padded = np.argwhere(~occupied), np.pad(occupied, 1, constant_values=True)  # outside counts occupied
    # a free voxel whose +x face neighbour is occupied and whose neighbours at its own x and below are free
    for index in free:
        block = padded[tuple(slice(i, i + 3) for i in index)]
        if block[2, 1, 1] and block[:2].sum() == 0:
            break
    else:
        pytest.fail("no free voxel beside a lone occupied face in this layout")
    centre = grid.centre_of(index)
    radius, margin = env.config.scene.uav.collision_radius, env.config.clearance_margin
    assert margin == pytest.approx(grid.voxel / 2 - radius)
    assert env.sensor.static_distance(centre) == pytest.approx(grid.voxel / 2)
    hover = np.zeros(3)
    env.place_uav(centre)
    _, reward, _, _, info = env.step(hover)
    assert info["reward_clearance"] == pytest.approx(0.0, abs=0.02)  # a centred UAV keeps the margin
    shift = 0.6 * margin
    env.place_uav(centre + [shift, 0.0, 0.0])  # 0.6 of the margin toward the wall: 0.6 of the unit
    _, reward, terminated, _, info = env.step(hover)
    assert not terminated and info["reward_clearance"] == pytest.approx(-2.0 * 0.6, abs=0.05)
    assert reward == sum(v for k, v in info.items() if k.startswith("reward_"))
    env.place_uav(centre - [shift, 0.0, 0.0])  # away from it: farther than the centre, no cost
    _, _, _, _, info = env.step(hover)
    assert info["reward_clearance"] == 0.0
    far = [v for v in free if not padded[tuple(slice(i, i + 3) for i in v)].any()][0]
    assert env.sensor.static_distance(grid.centre_of(far)) == np.inf
    with pytest.raises(ConfigError, match="clearance=-2 needs SceneConfig.uav.collision_radius"):
        UavNavEnv(
            permutation="perm2",
            reward=RewardConfig(clearance=-2.0),
            scene=SceneConfig(uav=UavConfig(collision_radius=0.25)),
        )


def _contacts_at(env, position):
    scene = env.scene
    data = mujoco.MjData(scene.model)
    data.qpos[scene.uav_qpos] = position
    data.mocap_pos[:] = env.data.mocap_pos
    mujoco.mj_forward(scene.model, data)
    return data.ncon


@pytest.mark.parametrize("name", sorted(PERMUTATIONS))
def test_spawn_validity_over_1000_resets(name):
    env = UavNavEnv(permutation=name)
    cfg = env.config
    for seed in range(1000):
        _, info = env.reset(seed=seed)
        ep = env.episode
        assert abs(np.linalg.norm(ep.goal - ep.start) - cfg.target_distance) <= cfg.distance_tolerance + 1e-9
        assert _contacts_at(env, ep.start) == 0 and _contacts_at(env, ep.goal) == 0
        assert ep.path and info["optimal_path_length"] >= info["start_goal_distance"] - 1e-9
        grid = env.scene.grid
        assert tuple(grid.index_of(ep.start)) == ep.path[0] and tuple(grid.index_of(ep.goal)) == ep.path[-1]
        if len(env.scene.mover_mocap):
            movers = env.data.mocap_pos[env.scene.mover_mocap]
            assert np.linalg.norm(movers - ep.start, axis=1).min() >= cfg.mover_clearance - 1e-9


def test_flight_into_a_wall_ends_with_a_static_collision():
    env = UavNavEnv(permutation="perm2")
    env.reset(seed=0)
    direction = facing_a_wall(env)  # fly along the wall's thin axis from 1 m in front of it
    for _ in range(20):
        _, reward, terminated, _, info = env.step(direction_index(direction))
        if terminated:
            break
    assert terminated and info["collision"] == "static" and not info["is_success"]
    assert info["reward_collision"] == env.config.reward.collision


def test_flight_into_a_mover_ends_with_a_dynamic_collision():
    env = UavNavEnv(permutation="perm3", scene=SceneConfig(**STILL_MOVER))
    env.reset(seed=0)
    command = facing_a_mover(env)
    for _ in range(20):
        _, _, terminated, _, info = env.step(direction_index(command))
        if terminated:
            break
    assert terminated and info["collision"] == "dynamic"


@pytest.mark.parametrize("name", ["perm1", "perm2"])
@pytest.mark.parametrize("mode", ["discrete", "continuous"])
def test_following_the_astar_path_reaches_the_goal(name, mode):
    env = gym.make(ENV_IDS[name], action_mode=mode)
    policy = AStarFollower(env)
    for seed in range(20):
        info, _ = fly_episode(env, policy, seed, policy.reset)
        assert info["is_success"], (seed, info)
        assert info["reward_goal"] == env.unwrapped.config.reward.goal
        assert info["path_length"] == pytest.approx(info["optimal_path_length"], rel=0.1)


def test_static_permutations_with_movers_are_flown_by_the_planner_mostly():
    env = gym.make(ENV_IDS["perm5"])
    policy = AStarFollower(env)
    outcomes = []
    for seed in range(20):
        info, _ = fly_episode(env, policy, seed, policy.reset)
        outcomes.append(info["collision"] if not info["is_success"] else "success")
    assert outcomes.count("static") == 0  # the planner's path never meets a static obstacle
    assert outcomes.count("success") >= 12


def test_discrete_actions_move_one_voxel():
    env = UavNavEnv(permutation="perm1")
    env.reset(seed=5)
    start = env.data.qpos[env.scene.uav_qpos].copy()
    env.step(direction_index((1, 0, 0)))
    env.step(HOVER)
    moved = env.data.qpos[env.scene.uav_qpos] - start
    np.testing.assert_allclose(moved, [env.config.scene.voxel_size, 0, 0], atol=0.03)
    assert DIRECTIONS[HOVER].tolist() == [0, 0, 0] and len(DIRECTIONS) == 27


def test_continuous_actions_are_clipped_and_nan_raises():
    env = UavNavEnv(permutation="perm1", action_mode="continuous")
    env.reset(seed=0)
    env.step(np.array([5.0, 0.0, 0.0]))
    assert env.data.ctrl[0] == pytest.approx(env.config.scene.uav.max_speed)
    with pytest.raises(ValueError, match="NaN or infinity"):
        env.step(np.array([np.nan, 0.0, 0.0]))
    with pytest.raises(ValueError, match="3 finite numbers"):
        env.step(np.zeros(2))


def test_discrete_bad_actions_raise():
    env = UavNavEnv(permutation="perm1")
    env.reset(seed=0)
    for bad in (27, -1, 2.5, float("nan")):
        with pytest.raises(ValueError, match="integer in \\[0, 26\\]"):
            env.step(bad)


def test_step_before_reset_raises():
    with pytest.raises(RuntimeError, match="call env.reset\\(\\) first"):
        UavNavEnv().step(0)


@pytest.mark.parametrize(
    "kwargs,match",
    [
        (dict(action_mode="joystick"), r"EnvConfig\.action_mode='joystick' is invalid"),
        (dict(target_distance=0), r"EnvConfig\.target_distance=0 is invalid"),
        (dict(target_distance=40.0), r"EnvConfig\.target_distance=40.0 is invalid"),
        (dict(goal_epsilon=-1), r"EnvConfig\.goal_epsilon=-1 is invalid"),
        (dict(control_period=0.15), r"EnvConfig\.control_period=0.15 is invalid: must be a whole multiple"),
        (dict(max_episode_steps=0), r"EnvConfig\.max_episode_steps=0 is invalid"),
        (dict(reward="sac"), r"RewardConfig\.reward='sac' is invalid: must be one of 'dqn', 'ddpg', 'ppo'"),
        (dict(render_camera="top"), r"EnvConfig\.render_camera='top' is invalid"),
        (dict(permutation="perm9"), r"permutation\.name='perm9' is invalid"),
        (dict(spawn_clearance=float("nan")), r"EnvConfig\.spawn_clearance=nan is invalid"),
        (dict(warp_speed=3), r"permutation_config\.overrides=\['warp_speed'\] is invalid"),
    ],
)
def test_bad_env_config_is_refused_at_construction(kwargs, match):
    with pytest.raises(ConfigError, match=match):
        UavNavEnv(**kwargs)


def test_rgb_array_render_is_lazy_and_closed():
    env = gym.make(ENV_IDS["perm2"], render_mode="rgb_array")
    env.reset(seed=0)
    assert env.unwrapped._viewer._renderer is None
    frame = env.render()
    assert frame.shape == (480, 640, 3) and frame.mean() > 10
    env.close()
    assert env.unwrapped._viewer._renderer is None


def test_make_vec_works():
    envs = gym.make_vec(ENV_IDS["perm1"], num_envs=2, vectorization_mode="sync")
    obs, _ = envs.reset(seed=0)
    assert obs["map"].shape == (2, 1, 15, 15, 15) and obs["goal"].shape == (2, 3)
    obs, reward, terminated, truncated, info = envs.step(envs.action_space.sample())
    assert reward.shape == (2,) and "is_success" in info
    envs.close()


@pytest.mark.slow
def test_100k_step_random_soak_has_no_nan_and_no_warning():
    steps = 0
    for name, mode, count in (
        ("perm1", "discrete", 50_000),
        ("perm3", "continuous", 30_000),
        ("complex", "discrete", 20_000),
    ):
        env = gym.make(ENV_IDS[name], action_mode=mode)
        env.reset(seed=0)
        env.action_space.seed(0)
        for _ in range(count):
            obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
            steps += 1
            assert np.isfinite(reward) and np.all(np.isfinite(obs["goal"]))
            if terminated or truncated:
                data = env.unwrapped.data
                assert not any(w.number for w in data.warning), name
                env.reset()
        assert not any(w.number for w in env.unwrapped.data.warning)
        assert np.all(np.isfinite(env.unwrapped.data.qpos))
    assert steps == 100_000


def test_unknown_override_on_a_config_is_refused():
    from uav_mujoco import EnvConfig

    with pytest.raises(
        ConfigError, match=r"UavNavEnv.overrides=\['warp'\] is invalid: unknown EnvConfig fields; valid are"
    ):
        UavNavEnv(EnvConfig(), warp=1)


def test_a_given_scene_is_used_as_it_is():
    env = UavNavEnv(permutation="perm3", scene=SceneConfig(kind="empty", n_movers=2))
    env.reset(seed=0)
    assert env.scene.config.kind == "empty" and len(env.scene.mover_geoms) == 2


def test_visited_and_revisited_channels_remember_entries():
    """A -> B -> A -> B: B is marked visited at once and revisited on its second entry; hovering adds none."""
    env = UavNavEnv(permutation="perm1", map=MapConfig(channels=("occupancy", "visited", "revisited")))
    obs, _ = env.reset(seed=0)
    c = env.config.map.size // 2
    here, east = (c, c, c), (c + 1, c, c)
    assert obs["map"][1][here] == 1 and obs["map"][1].sum() == 1 and obs["map"][2].sum() == 0
    forth, back = direction_index((1, 0, 0)), direction_index((-1, 0, 0))
    seen = []
    for action in (forth, back, HOVER, forth):
        obs, _, terminated, _, _ = env.step(action)
        assert not terminated
        seen.append((int(obs["map"][1].sum()), int(obs["map"][2].sum())))
    # the window moves with the UAV: after the last step it sits on B, with A to its west
    assert seen == [(2, 0), (2, 1), (2, 1), (2, 2)]
    assert obs["map"][2][here] == 1 and obs["map"][2][(c - 1, c, c)] == 1 and obs["map"][2][east] == 0
    env.reset(seed=0)
    assert env.sensor.observe(env.data)[2].sum() == 0  # the reset forgets
