"""The compiled kernels compute what the Python reference computes, drawing the same random numbers."""

import os
import subprocess
import sys

import mujoco
import numpy as np
import pytest

from uav_mujoco.env.config import permutation_config
from uav_mujoco.env.spawn import sample_episode
from uav_mujoco.lattice import compiled
from uav_mujoco.lattice.grid import VoxelGrid
from uav_mujoco.lattice.occupancy import rasterise, sphere_voxels, voxelise
from uav_mujoco.lattice.planning import GridPlanner, largest_component
from uav_mujoco.lattice.regions import summed_volume
from uav_mujoco.scene.build import _grow_box, _plan_movers, build_scene
from uav_mujoco.scene.config import SceneConfig
from uav_mujoco.scene.layout import generate_layout
from uav_mujoco.scene.movers import MoverSet

pytest.importorskip("numba")
KERNELS = compiled.kernels()
GRID = VoxelGrid.covering((-5.0, -5.0, 0.0), (5.0, 5.0, 4.0), 0.5)


def test_kernels_are_in_use():
    assert KERNELS is not None and compiled.kernels("layout_kernels") is not None


def test_astar_paths_equal_the_reference(rng):
    for trial in range(40):
        occupied = rng.random((12, 11, 7)) < (0.2 if trial % 2 else 0.45)
        fast, slow = GridPlanner(occupied), GridPlanner(occupied, compiled=False)
        assert fast.compiled and not slow.compiled
        free = np.argwhere(~occupied)
        for _ in range(6):
            a, b = free[rng.integers(len(free))], free[rng.integers(len(free))]
            assert fast.plan(a, b) == slow.plan(a, b)


def test_largest_region_equals_the_reference(rng):
    for trial in range(40):
        free = rng.random((14, 9, 6)) < 0.3 + 0.02 * trial
        assert np.array_equal(largest_component(free), largest_component(free, compiled=False))


def test_mover_boxes_and_plans_equal_the_reference(rng):
    for trial in range(60):
        free = rng.random(GRID.shape) < (0.93 if trial % 2 else 0.6)
        table, cells = summed_volume(free), np.argwhere(free)
        seed = int(rng.integers(2**31))
        a, b = np.random.default_rng(seed), np.random.default_rng(seed)
        box_a = _grow_box(table, cells[0], a)
        box_b = _grow_box(table, cells[0], b, compiled=False)
        assert all(np.array_equal(x, y) for x, y in zip(box_a, box_b))
        config = SceneConfig(kind="static", n_movers=int(rng.integers(1, 10)))
        outcomes = []
        for generator, use_kernel in ((a, True), (b, False)):
            try:
                outcomes.append(_plan_movers(config, GRID, table, cells, generator, compiled=use_kernel))
            except Exception as error:  # the same failure either way
                outcomes.append(str(error))
        assert outcomes[0] == outcomes[1]
        assert a.random() == b.random()  # the generators were left in the same state


@pytest.mark.parametrize("name", ["perm2", "perm6", "complex"])
def test_layouts_equal_the_reference(name):
    config = permutation_config(name).scene
    for seed in range(60):
        a, b = np.random.default_rng(seed), np.random.default_rng(seed)
        outcomes = []
        for generator, use_kernel in ((a, True), (b, False)):
            try:
                outcomes.append(generate_layout(config, generator, compiled=use_kernel))
            except Exception as error:
                outcomes.append(str(error))
        assert outcomes[0] == outcomes[1]
        assert a.random() == b.random()


@pytest.mark.parametrize("kind", ["static", "complex"])
def test_rasterised_boxes_and_cylinders_equal_the_line_rule(kind):
    for seed in range(25):
        scene = build_scene(SceneConfig(kind=kind), np.random.default_rng(seed))
        data = mujoco.MjData(scene.model)
        mujoco.mj_kinematics(scene.model, data)
        reference = np.zeros(scene.grid.shape, dtype=bool)
        cells = voxelise(scene.model, data, scene.static_geoms, scene.grid)
        cells = cells[scene.grid.contains_index(cells)]
        reference[tuple(cells.T)] = True
        assert np.array_equal(rasterise(scene.model, data, scene.static_geoms, scene.grid), reference)


def test_sphere_layer_equals_sphere_voxels(rng):
    for _ in range(40):
        centres = rng.uniform(GRID.lo, GRID.hi, size=(int(rng.integers(1, 8)), 3))
        first = GRID.index_of(centres[0]) - 7
        layer = np.zeros((15, 15, 15), dtype=np.uint8)
        KERNELS.sphere_layer(layer, centres, 0.25, GRID.lo, GRID.voxel, 2, first)
        cells = sphere_voxels(centres, 0.25, GRID) - first
        cells = cells[np.all((cells >= 0) & (cells < 15), axis=1)]
        expected = np.zeros_like(layer)
        expected[tuple(cells.T)] = 1
        assert np.array_equal(layer, expected)


def test_mover_motion_equals_the_reference():
    scene = build_scene(SceneConfig(kind="static", n_movers=9), np.random.default_rng(4))
    fast, slow = MoverSet(scene.movers.plans, seed=3), MoverSet(scene.movers.plans, seed=3)
    for _ in range(400):
        fast.advance(0.1)
        slow._advance_bounce(slow._bounce, 0.1)
        slow._advance_orbit(slow._orbit, 0.1)
        slow._advance_waypoints(slow._waypoint, 0.1)
        assert np.array_equal(fast.pos, slow.pos)
    assert np.array_equal(fast.target, slow.target)


def test_spawn_draws_equal_the_reference():
    config = permutation_config("perm6")
    for seed in range(20):
        scene = build_scene(config.scene, np.random.default_rng(seed))
        avoid = scene.movers.reset()
        episodes = []
        for use_kernel in (True, False):
            planner = GridPlanner(scene.occupied, compiled=use_kernel)
            generator = np.random.default_rng(seed)
            episode = sample_episode(scene, generator, 7.0, 0.25, 0.5, avoid, 1.5, 0.5, planner=planner)
            episodes.append((episode.start.tolist(), episode.goal.tolist(), episode.path, generator.random()))
        assert episodes[0] == episodes[1]


_DIGEST = """
import hashlib
from uav_mujoco.env.nav_env import make_env
h = hashlib.sha256()
for name in ("perm3", "complex"):
    env = make_env(name).unwrapped
    env.action_space.seed(0)
    for seed in range(4):
        obs, _ = env.reset(seed=seed)
        for _ in range(15):
            obs, reward, terminated, _, _ = env.step(env.action_space.sample())
            h.update(obs["map"].tobytes() + obs["goal"].tobytes() + repr(reward).encode())
            if terminated:
                break
print(h.hexdigest())
"""


def test_the_pure_python_path_gives_the_same_episodes():
    """End to end, in fresh processes: UAV_MUJOCO_PURE_PYTHON=1 switches every kernel off."""
    digests = []
    for pure in ("0", "1"):
        env = {**os.environ, "UAV_MUJOCO_PURE_PYTHON": pure}
        out = subprocess.run([sys.executable, "-c", _DIGEST], env=env, capture_output=True, text=True, check=True)
        digests.append(out.stdout.strip())
    assert digests[0] == digests[1] and len(digests[0]) == 64
