import filecmp

import mujoco
import numpy as np
import pytest

from uav_mujoco.errors import ConfigError
from uav_mujoco.export import ASSETS, export_assets, write_spec
from uav_mujoco.scene.build import build_scene
from uav_mujoco.scene.config import SceneConfig, UavConfig
from uav_mujoco.scene.uav_body import UAV_COLLISION

KINDS = [("empty", 0), ("static", 4), ("complex", 10)]


def _model_arrays(model):
    return {
        name: getattr(model, name).copy()
        for name in ("geom_pos", "geom_size", "geom_quat", "geom_type", "body_pos", "body_mass")
    }


@pytest.mark.parametrize("kind,movers", KINDS)
def test_same_seed_same_model(kind, movers):
    config = SceneConfig(kind=kind, n_movers=movers)
    a = build_scene(config, np.random.default_rng(7))
    b = build_scene(config, np.random.default_rng(7))
    c = build_scene(config, np.random.default_rng(8))
    assert a.spec.to_xml() == b.spec.to_xml()
    for name, value in _model_arrays(a.model).items():
        np.testing.assert_array_equal(value, _model_arrays(b.model)[name])
    assert (a.occupied == b.occupied).all()
    if kind != "empty" or movers:
        assert a.spec.to_xml() != c.spec.to_xml()


@pytest.mark.parametrize("kind,movers", KINDS)
def test_stable_names_by_kind(kind, movers):
    scene = build_scene(SceneConfig(kind=kind, n_movers=movers), np.random.default_rng(0))
    names = {scene.model.geom(i).name for i in range(scene.model.ngeom)}
    cfg = scene.config
    for element, field in (("wall", "n_walls"), ("pillar", "n_pillars"), ("floating", "n_floating")):
        assert {f"{element}_{i}" for i in range(cfg.active_count(field))} <= names
    for i in range(cfg.active_count("n_tunnels")):
        assert {f"tunnel_{i}_left", f"tunnel_{i}_right", f"tunnel_{i}_roof"} <= names
    assert {f"mover_{i}" for i in range(movers)} <= names
    assert {"floor", "ceiling", "boundary_0", "boundary_3", UAV_COLLISION} <= names
    assert scene.model.nmocap == movers + 1  # movers and the goal marker


def _probe_contacts(scene, position):
    data = mujoco.MjData(scene.model)
    data.qpos[scene.uav_qpos] = position
    mujoco.mj_forward(scene.model, data)
    touched = set()
    for c in data.contact[: data.ncon]:
        other = c.geom2 if c.geom1 == scene.uav_geom else c.geom1
        touched.add(scene.model.geom(other).name)
    return touched


def test_probe_contacts_find_walls_and_pillars_where_the_builder_put_them():
    scene = build_scene(SceneConfig(kind="static"), np.random.default_rng(3))
    model = scene.model
    r = scene.config.uav.collision_radius
    for name, kind in scene.elements.items():
        if kind not in ("wall", "pillar"):
            continue
        g = model.geom(name)
        pos, size = g.pos.copy(), g.size.copy()
        z = 0.5 * min(size[2] if kind == "wall" else size[1], 1.0)
        # the probe touches the face when 0.5 r inside it and not when 0.05 m outside it
        half_x = size[0]
        assert name in _probe_contacts(scene, [pos[0] + half_x + 0.5 * r, pos[1], z]), name
        assert name not in _probe_contacts(scene, [pos[0] + half_x + r + 0.05, pos[1], z]), name
        assert name in _probe_contacts(scene, [pos[0], pos[1], z]), name


@pytest.mark.parametrize("kind,movers", KINDS)
def test_stepping_each_kind_raises_no_warning(kind, movers):
    scene = build_scene(SceneConfig(kind=kind, n_movers=movers), np.random.default_rng(1))
    data = mujoco.MjData(scene.model)
    data.qpos[scene.uav_qpos] = scene.grid.centre_of(np.argwhere(scene.free_region)[0])
    rng = np.random.default_rng(0)
    while data.time < 2.0:
        data.ctrl[:] = rng.uniform(-4, 4, 3)
        if movers:
            data.mocap_pos[scene.mover_mocap] = scene.movers.advance(scene.model.opt.timestep)
        mujoco.mj_step(scene.model, data)
    assert [w.number for w in data.warning] == [0] * len(data.warning)
    assert np.all(np.isfinite(data.qpos))


@pytest.mark.parametrize("kind,movers", KINDS)
def test_export_round_trip(tmp_path, kind, movers):
    scene = build_scene(SceneConfig(kind=kind, n_movers=movers), np.random.default_rng(2))
    path = write_spec(scene.spec, tmp_path / "scene", "scene")
    loaded = mujoco.MjModel.from_xml_path(str(path))
    for attr in ("nbody", "ngeom", "nmocap", "nu", "nmesh"):
        assert getattr(loaded, attr) == getattr(scene.model, attr), attr


def test_committed_assets_match_the_generator(tmp_path):
    export_assets(tmp_path)
    fresh = sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*") if p.is_file())
    committed = sorted(p.relative_to(ASSETS) for p in ASSETS.rglob("*") if p.is_file() and p.name != "README.md")
    assert fresh == committed  # every committed model file is the generator's (assets/README.md documents them)
    for rel in fresh:
        assert filecmp.cmp(tmp_path / rel, ASSETS / rel, shallow=False), (
            f"assets/{rel} is stale: run python -m uav_mujoco.export --assets"
        )


def test_committed_assets_load_anywhere_and_step_cleanly(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    xmls = sorted(ASSETS.rglob("*.xml"))
    assert len(xmls) == 8
    for xml in xmls:
        model = mujoco.MjModel.from_xml_path(str(xml))
        data = mujoco.MjData(model)
        if model.nkey:
            mujoco.mj_resetDataKeyframe(model, data, 0)
        while data.time < 1.0:
            mujoco.mj_step(model, data)
        assert not any(w.number for w in data.warning), xml


def test_movers_stay_out_of_static_obstacles_for_60_seconds():
    for kind in ("static", "complex"):
        scene = build_scene(SceneConfig(kind=kind, n_movers=10), np.random.default_rng(4))
        model, data = scene.model, mujoco.MjData(scene.model)
        scene.movers.reset()
        motions = {p.motion for p in scene.movers.plans}
        assert motions == {"bounce", "orbit", "waypoints"}
        fromto = np.zeros(6)
        obstacles = [g for g in scene.static_geoms if scene.elements.get(model.geom(g).name) != "arena"]
        lo, hi = scene.grid.lo, scene.grid.hi
        dt = 0.2
        for step in range(int(60 / dt)):
            data.mocap_pos[scene.mover_mocap] = scene.movers.advance(dt)
            mujoco.mj_kinematics(model, data)
            for m in scene.mover_geoms:
                centre = data.geom_xpos[m]
                assert np.all(centre - scene.config.mover_radius >= lo - 1e-9)
                assert np.all(centre + scene.config.mover_radius <= hi + 1e-9)
                for g in obstacles:
                    gap = mujoco.mj_geomDistance(model, data, int(m), int(g), 1.0, fromto)
                    assert gap > 0, (kind, step, model.geom(m).name, model.geom(g).name, gap)


def test_movers_move_at_their_speed():
    scene = build_scene(SceneConfig(kind="static", n_movers=6, mover_speed_range=(0.5, 0.5)), np.random.default_rng(5))
    start = scene.movers.reset().copy()
    after = scene.movers.advance(0.01)
    # orbits move along an arc; over 0.01 s the chord differs from it by < 1e-7 m
    np.testing.assert_allclose(np.linalg.norm(after - start, axis=1), 0.005, atol=1e-6)


@pytest.mark.parametrize(
    "kwargs,field",
    [
        (dict(kind="maze"), "kind"),
        (dict(arena_size=(10, 0, 4)), "arena_size"),
        (dict(arena_size=(10, -1, 4)), "arena_size"),
        (dict(arena_size=(1, 10, 4)), "arena_size"),
        (dict(voxel_size=0), "voxel_size"),
        (dict(voxel_size=float("nan")), "voxel_size"),
        (dict(kind="static", n_walls=-1), "n_walls"),
        (dict(kind="static", n_pillars=2.5), "n_pillars"),
        (dict(kind="static", n_pillars=400), "n_pillars"),
        (dict(kind="complex", n_floating=200), "n_floating"),
        (dict(n_movers=-2), "n_movers"),
        (dict(n_movers=500), "n_movers"),
        (dict(mover_motions=("zigzag",)), "mover_motions"),
        (dict(mover_motions=()), "mover_motions"),
        (dict(mover_speed_range=(0.0, 1.0)), "mover_speed_range"),
        (dict(mover_speed_range=(1.0, 0.5)), "mover_speed_range"),
        (dict(mover_speed_range=(-1.0, 1.0)), "mover_speed_range"),
        (dict(mover_radius=0), "mover_radius"),
        (dict(wall_thickness=-0.1), "wall_thickness"),
        (dict(wall_length_range=(2, 50)), "wall_length_range"),
        (dict(floating_size_range=(0.5, 3.5)), "floating_size_range"),
        (dict(pillar_radius_range=(0.3, 0.1)), "pillar_radius_range"),
        (dict(tunnel_inner=(1.0, 0.0)), "tunnel_inner"),
        (dict(timestep=0), "timestep"),
    ],
)
def test_bad_scene_config_names_the_field(kwargs, field):
    with pytest.raises(ConfigError, match=rf"SceneConfig\.{field}=.* is invalid: "):
        SceneConfig(**kwargs)


@pytest.mark.parametrize("field", ["mass", "collision_radius", "velocity_gain", "max_acceleration", "max_speed"])
def test_bad_uav_config_names_the_field(field):
    with pytest.raises(ConfigError, match=rf"UavConfig\.{field}=0 is invalid: must be a finite number > 0"):
        UavConfig(**{field: 0})


def test_default_counts_follow_the_kind():
    static = SceneConfig(kind="static")
    assert static.active_count("n_walls") == 4 and static.active_count("n_floating") == 0
    from dataclasses import replace

    complex_ = replace(static, kind="complex")
    assert complex_.active_count("n_floating") == 5 and complex_.active_count("n_tunnels") == 2
