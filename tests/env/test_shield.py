"""The safety shield (``uav_mujoco.env.shield``, ``agents.shield``): masks from the map, the filters, flights."""

import numpy as np
from flights import facing_a_wall

from uav_mujoco import UavNavEnv
from uav_mujoco.env.actions import DIRECTIONS, HOVER, direction_index
from uav_mujoco.env.shield import (
    box_distances,
    filter_velocity,
    flown_points,
    masked_argmax,
    nearest_safe_move,
    safe_moves,
    safe_velocity,
)


def _window(*occupied):
    occupancy = np.zeros((15, 15, 15), dtype=np.uint8)
    for offset in occupied:
        occupancy[tuple(np.array(offset) + 7)] = 1
    return occupancy


def test_a_move_is_refused_where_any_voxel_of_its_box_is_occupied():
    face = safe_moves(_window((1, 0, 0)))
    assert not face[DIRECTIONS[:, 0] == 1].any() and face[DIRECTIONS[:, 0] != 1].all()  # 9 refused
    edge = safe_moves(_window((1, 1, 0)))
    refused = {tuple(d) for d in DIRECTIONS[~edge].astype(int)}
    assert refused == {(1, 1, -1), (1, 1, 0), (1, 1, 1)}  # the moves that pass beside or into the edge voxel
    corner = safe_moves(_window((-1, 1, 1)))
    assert {tuple(d) for d in DIRECTIONS[~corner].astype(int)} == {(-1, 1, 1)}
    assert safe_moves(_window((0, 0, 0)))[HOVER]  # hover stays allowed


def test_masked_choices_and_the_velocity_filter():
    mask = safe_moves(_window((1, 0, 0)))
    preferences = np.zeros(27)
    preferences[direction_index((1, 0, 0))] = 5.0
    preferences[direction_index((0, 1, 0))] = 1.0
    assert masked_argmax(preferences, mask) == direction_index((0, 1, 0))
    assert nearest_safe_move(np.array([1.0, 0.2, 0.0]), mask) == direction_index((0, 1, 0))
    assert np.allclose(filter_velocity(np.array([0.8, -0.3, 0.1]), _window((1, 0, 0))), [0.0, -0.3, 0.1])
    # an edge voxel blocks the diagonal: only the largest component is kept
    assert np.allclose(filter_velocity(np.array([0.8, 0.5, 0.0]), _window((1, 1, 0))), [0.8, 0.0, 0.0])


def test_a_shielded_flight_at_a_wall_stops_short_of_it():
    env = UavNavEnv(permutation="perm2")
    env.reset(seed=0)
    direction = facing_a_wall(env)
    preferences = np.zeros(27)
    preferences[direction_index(direction)] = 1.0  # the policy wants into the wall, every step
    preferences[HOVER] = 0.5  # and hovers where it cannot
    for _ in range(20):
        mask = env.action_masks()
        assert mask.shape == (27,) and mask[HOVER]
        _, _, terminated, _, info = env.step(masked_argmax(preferences, mask))
        assert info["collision"] == "none"
    assert not mask[direction_index(direction)]  # it ended in front of the wall, the move refused


def test_the_velocity_shield_predicts_the_flight_and_keeps_the_sphere_off_mapped_walls():
    env = UavNavEnv(permutation="perm1", action_mode="continuous", command_speed=2.5)
    env.reset(seed=0)
    limits = env.config.velocity_limits
    rng = np.random.default_rng(0)
    for _ in range(10):  # the servo model's step against the physics (in the empty arena)
        u, start, velocity = rng.uniform(-1, 1, 3), env.position, env.velocity
        predicted = flown_points(u[None], velocity, limits)[0, env.config.substeps - 1]
        env.step(u.astype(np.float32))
        assert np.linalg.norm(env.position - start - predicted) < 0.02
    wall = _window((1, -1, 0), (1, 0, 0), (1, 1, 0))  # a wall one voxel ahead along +x
    still = np.zeros(3)
    into = safe_velocity(np.array([1.0, 0.3, 0.0]), still, still, wall, limits)
    assert into[0] < 1.0  # full speed at the wall is refused; what is chosen flies clear of it
    flown = flown_points(into[None], still, limits)[0]
    assert box_distances(flown, wall[5:10, 5:10, 5:10], limits.voxel).min() >= limits.radius + limits.margin
    assert np.array_equal(safe_velocity(np.array([-1.0, 0.3, 0.0]), still, still, wall, limits), [-1.0, 0.3, 0.0])
    free = np.zeros((15, 15, 15), dtype=np.uint8)
    assert np.array_equal(safe_velocity(np.array([1.0, 1.0, 1.0]), still, still, free, limits), [1.0, 1.0, 1.0])
    # flying at the wall at full speed, it brakes or turns: no candidate that reaches the wall is chosen
    fast = np.array([2.5, 0.0, 0.0])
    chosen = safe_velocity(np.array([1.0, 0.0, 0.0]), np.array([0.05, 0.0, 0.0]), fast, wall, limits)
    flown = np.array([0.05, 0, 0]) + flown_points(chosen[None], fast, limits)[0]
    assert box_distances(flown, wall[5:10, 5:10, 5:10], 0.5).min() >= limits.radius + limits.margin or not chosen.any()


def test_evaluate_shield_adds_a_shielded_row_per_model(tmp_path):
    import json
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    out = tmp_path / "s"
    args = ["--model", "dqn", "--permutations", "perm6", "--episodes", "10", "--shield", "--out", str(out)]
    done = subprocess.run(
        [sys.executable, str(root / "training" / "evaluate.py"), *args], capture_output=True, text=True
    )
    assert done.returncode == 0, done.stderr[-2000:]
    rows = {r["policy"]: r for r in json.loads(out.with_suffix(".json").read_text())["rows"]}
    assert set(rows) == {"dqn", "dqn+shield"}
    assert rows["dqn+shield"]["static_collision_rate"] == 0.0
