"""One compiled model re-posed per layout (``scene_reuse``): the same model data, contacts and episodes as
a model compiled for each layout."""

import copy
import pickle

import mujoco
import numpy as np
import pytest

from uav_mujoco.env.config import permutation_config
from uav_mujoco.env.nav_env import UavNavEnv
from uav_mujoco.scene.build import build_scene
from uav_mujoco.scene.config import SceneConfig
from uav_mujoco.scene.reuse import ReusedModel

GEOM_FIELDS = ("geom_pos", "geom_quat", "geom_size", "geom_aabb", "geom_rbound")
CONFIGS = [SceneConfig(kind="static"), SceneConfig(kind="complex", n_movers=4), permutation_config("perm6").scene]


@pytest.mark.parametrize("config", CONFIGS, ids=lambda c: f"{c.kind}-{c.n_movers}")
def test_reused_model_holds_what_a_fresh_compile_holds(config):
    reuse = ReusedModel(config)
    models = set()
    for seed in range(12):
        fresh = build_scene(config, np.random.default_rng(seed))
        reused = build_scene(config, np.random.default_rng(seed), reuse=reuse)
        models.add(id(reused.model))
        ids = [fresh.model.geom(p.name).id for p in fresh.layout]
        assert reused.layout == fresh.layout
        for field in GEOM_FIELDS:
            np.testing.assert_allclose(getattr(reused.model, field)[ids], getattr(fresh.model, field)[ids], atol=1e-12)
        assert np.array_equal(reused.occupied, fresh.occupied)
        assert np.array_equal(reused.free_region, fresh.free_region)
        assert reused.movers.plans == fresh.movers.plans
        np.testing.assert_array_equal(reused.model.body_pos, fresh.model.body_pos)
    assert len(models) == 1


def _touching(scene, data, position) -> set[str]:
    data.qpos[scene.uav_qpos] = position
    mujoco.mj_forward(scene.model, data)
    pairs = data.contact.geom[: data.ncon]
    others = np.where(pairs[:, 0] == scene.uav_geom, pairs[:, 1], pairs[:, 0])
    return {scene.model.geom(int(g)).name for g in others}


def _ray_hits(scene, data, origin, direction) -> str:
    """The static geom (group 0) a ray from ``origin`` along ``direction`` hits first."""
    data.qpos[scene.uav_qpos] = [0.0, 0.0, -5.0]  # the UAV out of the way
    mujoco.mj_forward(scene.model, data)
    geomid = np.zeros(1, dtype=np.int32)
    group = np.array([1, 0, 0, 0, 0, 0], dtype=np.uint8)
    mujoco.mj_ray(scene.model, data, np.asarray(origin, float), np.asarray(direction, float), group, 1, -1, geomid)
    return scene.model.geom(int(geomid[0])).name


def _inside_any(scene, point) -> bool:
    i, j, k = scene.grid.index_of(point)
    return bool(scene.occupied[i, j, k])


def test_contacts_and_rays_follow_reposed_obstacles():
    """Probe bodies at an obstacle's new place collide with it, at its old place they do not; a ray cast
    back at the new place hits it. Checked for every wall and pillar over several re-posings."""
    config = SceneConfig(kind="static")
    reuse = ReusedModel(config)
    old = build_scene(config, np.random.default_rng(0), reuse=reuse)
    old_pos = {p.name: np.array(p.pos) for p in old.layout}
    checked_old = 0
    for seed in range(1, 6):
        scene = build_scene(config, np.random.default_rng(seed), reuse=reuse)
        assert scene.model is old.model
        data = mujoco.MjData(scene.model)
        for p in scene.layout:
            new = np.array([p.pos[0], p.pos[1], 1.0])
            assert p.name in _touching(scene, data, new), (seed, p.name)
            was = np.array([old_pos[p.name][0], old_pos[p.name][1], 1.0])
            if np.linalg.norm(was[:2] - new[:2]) > 2.0 and not _inside_any(scene, was):
                assert p.name not in _touching(scene, data, was), (seed, p.name)
                checked_old += 1
            # a ray cast back at the obstacle from 5 cm off its +x face (walls here are not rotated)
            face = [p.pos[0] + p.size[0] + 0.05, p.pos[1], 1.0]
            assert _ray_hits(scene, data, face, [-1.0, 0.0, 0.0]) == p.name, (seed, p.name)
        old_pos = {p.name: np.array(p.pos) for p in scene.layout}
    assert checked_old >= 10


@pytest.mark.parametrize("permutation", ["perm3", "perm6", "complex"])
def test_env_steps_identically_with_and_without_model_reuse(permutation):
    fast = UavNavEnv(permutation=permutation)
    slow = UavNavEnv(permutation=permutation, reuse_model=False)
    rng = np.random.default_rng(1)
    models = set()
    for seed in range(8):
        a, _ = fast.reset(seed=seed)
        b, _ = slow.reset(seed=seed)
        models.add(id(fast.scene.model))
        for _ in range(25):
            assert all(np.array_equal(a[k], b[k]) for k in a)
            action = int(rng.integers(27))
            a, ra, term, _, ia = fast.step(action)
            b, rb, _, _, ib = slow.step(action)
            assert ra == rb and ia == ib
            if term:
                break
    assert len(models) == 1


def test_a_reused_scene_exports_and_copies_its_current_layout():
    env = UavNavEnv(permutation="perm6")
    for seed in range(3):
        env.reset(seed=seed)
    scene = env.scene
    model = scene.spec.compile()
    ids = [model.geom(p.name).id for p in scene.layout]
    for field in GEOM_FIELDS:
        np.testing.assert_allclose(getattr(model, field)[ids], getattr(scene.model, field)[ids], atol=1e-12)
    movers = [model.body(f"mover_{i}").id for i in range(scene.config.n_movers)]
    np.testing.assert_allclose(model.body_pos[movers], scene.model.body_pos[movers])
    env.step(13)
    twins = [copy.deepcopy(env), pickle.loads(pickle.dumps(env))]
    expected = env.step(4)
    env.reset(seed=7)
    for twin in twins:
        got = twin.step(4)
        assert np.array_equal(expected[0]["map"], got[0]["map"]) and expected[1:4] == got[1:4]
        twin.reset(seed=7)
        assert np.array_equal(twin.scene.occupied, env.scene.occupied)
        assert twin.scene.model is not env.scene.model


def test_a_layout_with_other_elements_is_refused():
    reuse = ReusedModel(SceneConfig(kind="static"))
    build_scene(SceneConfig(kind="static"), np.random.default_rng(0), reuse=reuse)
    with pytest.raises(ValueError, match="differ from the compiled model"):
        build_scene(SceneConfig(kind="static", n_walls=1), np.random.default_rng(0), reuse=reuse)
