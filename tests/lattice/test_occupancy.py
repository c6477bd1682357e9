"""The ray-cast voxel map against an independent reference (dense point sampling, analytic geometry).

Agreement required: no voxel with 5 % or more of its sample points (8^3 or 6^3 per voxel) inside a
geom is left free, and at most 1 % of the voxels holding any sample point inside are (a corner sliver
narrower than the voxel/2 spacing of the sample lines can fall between them); a voxel marked occupied
without a sample point inside must touch a reference voxel (26-adjacent: it holds a sliver thinner than
the sample spacing); and IoU >= 0.75 per geom (0.7 on whole scenes).
"""

import mujoco
import numpy as np
import pytest
import trimesh
from reference import sampled_occupancy

from uav_mujoco.env.nav_env import UavNavEnv
from uav_mujoco.env.sensor import MapConfig, VoxelSensor
from uav_mujoco.lattice.grid import VoxelGrid
from uav_mujoco.lattice.occupancy import rasterise, sphere_voxels, voxelise
from uav_mujoco.lattice.planning import OFFSETS
from uav_mujoco.scene.build import build_scene
from uav_mujoco.scene.config import SceneConfig


def _mixed_scene():
    spec = mujoco.MjSpec()
    rock = trimesh.creation.icosphere(subdivisions=1, radius=0.6)
    spec.add_mesh(name="rock", uservert=rock.vertices.ravel().tolist(), userface=rock.faces.ravel().tolist())
    G = mujoco.mjtGeom
    w = spec.worldbody
    w.add_geom(name="rot_box", type=G.mjGEOM_BOX, pos=[-2.1, -1.9, 1.3], size=[0.9, 0.3, 0.5], euler=[0.3, 0.5, 0.7])
    w.add_geom(name="tilt_cyl", type=G.mjGEOM_CYLINDER, pos=[1.7, -1.6, 1.6], size=[0.4, 0.8, 0], euler=[0.8, 0.2, 0])
    w.add_geom(name="capsule", type=G.mjGEOM_CAPSULE, pos=[-1.6, 1.9, 1.4], size=[0.3, 0.7, 0], euler=[0, 1.1, 0.4])
    w.add_geom(name="rock", type=G.mjGEOM_MESH, meshname="rock", pos=[1.9, 1.8, 1.7], euler=[0.2, 0.3, 0.1])
    w.add_geom(name="ball", type=G.mjGEOM_SPHERE, pos=[0.1, 0.2, 2.1], size=[0.45, 0, 0])
    uav = w.add_body(name="uav", pos=[0, -3, 1])
    uav.add_joint(type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[1, 0, 0])
    uav.add_geom(type=G.mjGEOM_SPHERE, size=[0.15, 0, 0])
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    return model, data


def _adjacent(mask: np.ndarray) -> np.ndarray:
    grown = mask.copy()
    padded = np.pad(mask, 1)
    n = mask.shape
    for o in OFFSETS:
        grown |= padded[1 + o[0] : 1 + o[0] + n[0], 1 + o[1] : 1 + o[1] + n[1], 1 + o[2] : 1 + o[2] + n[2]]
    return grown


def _check_agreement(ours: np.ndarray, fraction: np.ndarray, min_iou: float = 0.75):
    """``fraction`` covers ``ours`` plus a one-voxel margin on every side."""
    near = _adjacent(fraction > 0)[1:-1, 1:-1, 1:-1]
    fraction = fraction[1:-1, 1:-1, 1:-1]
    ref = fraction > 0
    missed = ref & ~ours
    assert not (missed & (fraction >= 0.05)).any(), f"missed a voxel {fraction[missed].max():.0%} inside a geom"
    assert missed.sum() <= 0.01 * ref.sum(), f"missed {missed.sum()} of {ref.sum()} voxels"
    extra = ours & ~ref
    assert not (extra & ~near).any(), "an occupied voxel lies away from the geom"
    iou = (ours & ref).sum() / max((ours | ref).sum(), 1)
    assert iou >= min_iou, iou


@pytest.mark.parametrize("name", ["rot_box", "tilt_cyl", "capsule", "rock", "ball"])
def test_each_geom_type_matches_the_sampled_reference(name):
    model, data = _mixed_scene()
    grid = VoxelGrid.covering((-4, -4, 0), (4, 4, 4), 0.5)
    g = model.geom(name).id
    ours = rasterise(model, data, [g], grid)
    assert ours.sum() > 10
    # the reference is sampled over the geom's voxels plus a margin; nothing may be marked beyond it
    cells = np.argwhere(ours)
    lo, hi = cells.min(axis=0) - 2, cells.max(axis=0) + 3
    window = np.zeros(tuple(hi - lo), dtype=bool)
    window[tuple(slice(max(-a, 0), None) for a in lo)] = ours[tuple(slice(max(a, 0), b) for a, b in zip(lo, hi))]
    fraction = sampled_occupancy(model, data, [g], lo, tuple(hi - lo), grid, samples=8)
    assert ours.sum() == window.sum()
    _check_agreement(window[1:-1, 1:-1, 1:-1], fraction)


def test_numpy_and_mujoco_ray_paths_agree_on_every_kind():
    for kind in ("static", "complex"):
        scene = build_scene(SceneConfig(kind=kind, n_movers=4), np.random.default_rng(11))
        data = mujoco.MjData(scene.model)
        mujoco.mj_kinematics(scene.model, data)
        a = voxelise(scene.model, data, scene.static_geoms, scene.grid)
        b = voxelise(scene.model, data, scene.static_geoms, scene.grid, mujoco_rays=True)
        assert set(map(tuple, a.tolist())) == set(map(tuple, b.tolist()))


def test_sphere_fast_path_equals_the_general_path(rng):
    scene = build_scene(SceneConfig(kind="static", n_movers=10), np.random.default_rng(1))
    model, data = scene.model, mujoco.MjData(scene.model)
    wide = (scene.grid.lo - 2, scene.grid.hi + 2)
    for _ in range(200):
        data.mocap_pos[scene.mover_mocap] = rng.uniform(scene.grid.lo, scene.grid.hi, size=(10, 3))
        mujoco.mj_kinematics(model, data)
        fast = sphere_voxels(data.geom_xpos[scene.mover_geoms], scene.config.mover_radius, scene.grid)
        general = voxelise(model, data, scene.mover_geoms, scene.grid, bounds=wide)
        assert set(map(tuple, fast.tolist())) == set(map(tuple, general.tolist()))


@pytest.mark.parametrize("kind,movers", [("empty", 4), ("static", 10), ("complex", 10)])
def test_local_map_matches_the_reference_on_seeded_scenes(kind, movers):
    env = UavNavEnv(
        permutation={"empty": "perm1", "static": "perm6", "complex": "complex"}[kind],
        scene=SceneConfig(kind=kind, n_movers=movers),
    )
    for seed in range(4):
        obs, _ = env.reset(seed=seed)
        for _ in range(5):
            obs, _, terminated, *_ = env.step(env.action_space.sample())
            if terminated:
                break
        scene, data, sensor = env.scene, env.data, env.sensor
        first = sensor.window_origin_index(data.xpos[scene.uav_body])
        n = env.config.map.size
        geoms = np.concatenate([scene.static_geoms, scene.mover_geoms])
        fraction = sampled_occupancy(scene.model, data, geoms, first - 1, (n + 2,) * 3, scene.grid, samples=6)
        idx = first - 1 + np.stack(np.meshgrid(*(np.arange(n + 2),) * 3, indexing="ij"), axis=-1)
        outside = ~scene.grid.contains_index(idx)
        fraction[outside] = 1.0
        ours = sensor.observe(data)[0].astype(bool)
        _check_agreement(ours, fraction, min_iou=0.7)


def test_foreign_model_sensor_from_any_geoms():
    model, data = _mixed_scene()
    grid = VoxelGrid.covering((-4, -4, 0), (4, 4, 4), 0.5)
    static = rasterise(model, data, range(model.ngeom - 1), grid)
    sensor = VoxelSensor(model, grid, static, [], model.body("uav").id, MapConfig(size=15))
    local = sensor.observe(data)
    assert local.shape == (1, 15, 15, 15) and local.dtype == np.uint8
    first = sensor.window_origin_index(data.xpos[model.body("uav").id])
    # the window holds the same voxels as the global grid where it overlaps it
    i, j, k = first
    inner = static[max(i, 0) : i + 15, max(j, 0) : j + 15, max(k, 0) : k + 15]
    view = local[0, max(-i, 0) :, max(-j, 0) :, max(-k, 0) :][: inner.shape[0], : inner.shape[1], : inner.shape[2]]
    np.testing.assert_array_equal(view, inner)


def test_motion_channels_and_visibility():
    cfg = MapConfig(channels=("occupancy", "movers", "previous", "occluded"), visibility=True)
    env = UavNavEnv(permutation="perm4", map=cfg)
    obs, _ = env.reset(seed=3)
    assert obs["map"].shape == (4, 15, 15, 15)
    assert not obs["map"][2].any()  # no previous map after reset
    first = obs["map"][0].copy()
    obs, *_ = env.step(13)
    np.testing.assert_array_equal(obs["map"][2], first)
    occupancy, movers, _, occluded = obs["map"]
    assert not (occupancy & occluded).any()
    assert not (movers & ~occupancy.astype(bool)).any()
    assert occluded.any()  # the ground and the arena beyond the floor hide what lies behind them
    centre = 7
    assert occluded[centre, centre, 0] == 1  # two voxels under the floor are out of sight


def test_movers_previous_is_last_steps_movers_in_this_steps_window():
    env = UavNavEnv(permutation="perm6", map=MapConfig(channels=("occupancy", "movers", "movers_previous")))
    obs, _ = env.reset(seed=4)
    assert not obs["map"][2].any()  # nothing before the reset
    seen = shifted = 0
    for action in (22, 22, 4, 16, 13, 10):  # moves that shift the window, and a hover
        before, origin = obs["map"][1].copy(), env.sensor.window_origin_index(env.position)
        obs, _, terminated, truncated, _ = env.step(action)
        now = env.sensor.window_origin_index(env.position)
        expected = np.zeros_like(before)
        for cell in np.argwhere(before):  # each mover voxel of the last step, in this window's indices
            moved = cell + origin - now
            if np.all((moved >= 0) & (moved < 15)):
                expected[tuple(moved)] = 1
        np.testing.assert_array_equal(obs["map"][2], expected)
        assert not (obs["map"][2] & obs["map"][0] & ~obs["map"][1].astype(bool)).any()  # never a static voxel
        seen += int(expected.any())
        shifted += int(np.any(origin != now))
        if terminated or truncated:
            break
    assert seen and shifted  # movers in view, and a window that moved under them


def test_map_config_errors():
    from uav_mujoco.errors import ConfigError

    with pytest.raises(ConfigError, match="MapConfig.size=14 is invalid: must be odd"):
        MapConfig(size=14)
    with pytest.raises(ConfigError, match="MapConfig.channels=.* is invalid: each entry must be one of"):
        MapConfig(channels=("depth",))
    with pytest.raises(ConfigError, match="'occluded' needs visibility=True"):
        MapConfig(channels=("occupancy", "occluded"))
