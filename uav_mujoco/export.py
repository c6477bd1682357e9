"""Export scenes, the UAV and the moving drone as MJCF plus mesh files, for use in other MuJoCo projects.

    python -m uav_mujoco.export --permutation perm3 --seed 0 --out my_scene/
    python -m uav_mujoco.export --kind complex --movers 4 --seed 7 --out my_scene/
    python -m uav_mujoco.export --uav --out my_uav/
    python -m uav_mujoco.export --assets            # regenerate the committed assets/ folder

Each folder holds ``<name>.xml`` and ``meshes/``; the XML finds its meshes relative to itself, so it loads
with ``mujoco.MjModel.from_xml_path`` from any working directory.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace
from pathlib import Path

import mujoco
import numpy as np

from uav_mujoco.atomic import atomic_folder
from uav_mujoco.cli_help import HelpFormatter
from uav_mujoco.env.config import PERMUTATIONS, permutation_config
from uav_mujoco.env.spawn import sample_episode
from uav_mujoco.errors import ConfigError
from uav_mujoco.scene.build import build_scene
from uav_mujoco.scene.config import SCENE_KINDS, SceneConfig, UavConfig
from uav_mujoco.scene.meshes import quadrotor_mesh
from uav_mujoco.scene.uav_body import UAV_MESH, UAV_SPAN, add_mover, add_uav, configure_physics

ASSETS = Path(__file__).resolve().parent.parent / "assets"
MESH_DIR = "meshes"


def write_spec(spec: mujoco.MjSpec, folder: str | Path, name: str) -> Path:
    """Write ``spec`` as ``folder/name.xml`` with its mesh assets under ``folder/meshes`` (atomically).

    A spec without file assets (meshes inlined) is written alone, with no ``meshdir``."""
    folder = Path(folder)
    assets = dict(spec.assets)
    previous = spec.meshdir
    spec.meshdir = MESH_DIR if assets else ""
    try:
        xml = spec.to_xml()
    finally:
        spec.meshdir = previous
    # MuJoCo writes <size nkey="..."/> for keyframes; attaching such a model into another spec then
    # warns of an nkey conflict. Keyframes need no size entry, so it is left out.
    xml = "\n".join(line for line in xml.splitlines() if not line.strip().startswith("<size nkey=")) + "\n"
    with atomic_folder(folder) as tmp:
        if assets:
            (tmp / MESH_DIR).mkdir()
        for filename, data in sorted(assets.items()):
            (tmp / MESH_DIR / filename).write_bytes(bytes(data))
        (tmp / f"{name}.xml").write_text(xml)
    return folder / f"{name}.xml"


def uav_spec(config: UavConfig = UavConfig()) -> mujoco.MjSpec:
    """The UAV alone (three slide joints, velocity servos), with a 'hover' keyframe 1 m up.

    Its frame mesh is inlined as vertices and faces, so the MJCF refers to no file: it loads, is
    ``<include>``d and ``MjSpec.attach``ed from any folder."""
    spec = mujoco.MjSpec()
    spec.modelname = "uav"
    configure_physics(spec, SceneConfig().timestep)
    add_uav(spec, config)
    inline_mesh(spec, UAV_MESH, quadrotor_mesh(UAV_SPAN))
    spec.add_key(name="hover", qpos=[0.0, 0.0, 1.0])
    return spec


def inline_mesh(spec: mujoco.MjSpec, name: str, mesh) -> None:
    """Replace mesh asset ``name``'s file by the trimesh ``mesh``'s vertices and faces, written in the MJCF."""
    asset = spec.mesh(name)
    filename = asset.file
    asset.file = ""
    asset.content_type = ""
    asset.uservert = np.round(mesh.vertices, 6).ravel().tolist()
    asset.userface = mesh.faces.ravel().tolist()
    kept = {k: v for k, v in spec.assets.items() if k != filename}
    spec.assets.clear()  # assigning a dict to MjSpec.assets merges into it
    spec.assets.update(kept)


def mover_spec() -> mujoco.MjSpec:
    """One moving drone alone: a mocap body with a quadrotor visual and a collision sphere."""
    spec = mujoco.MjSpec()
    spec.modelname = "mover"
    configure_physics(spec, SceneConfig().timestep)
    add_mover(spec, 0, SceneConfig().mover_radius, pos=(0.0, 0.0, 1.0))
    return spec


def scene_spec(config: SceneConfig, seed: int, target_distance: float | None = None) -> mujoco.MjSpec:
    """A built scene's spec with a 'start' keyframe placing every UAV (``config.n_uavs``) at a sampled start
    point, its goal marker at its goal."""
    rng = np.random.default_rng(seed)
    scene = build_scene(config, rng)
    start = scene.movers.reset()
    episodes: list = []
    for _ in range(config.n_uavs):
        taken = [p for e in episodes for p in (e.start, e.goal)]
        episodes.append(
            sample_episode(
                scene,
                rng,
                target_distance or 4.0,
                0.25,
                0.5,
                avoid=start,
                avoid_radius=1.5,
                apart=taken,
                apart_radius=config.uav_spacing,
            )  # fmt: skip
        )
    spec = scene.spec
    spec.body("goal").pos = episodes[0].goal.tolist()
    qpos = np.concatenate([e.start - scene.uav_origin_of[i] for i, e in enumerate(episodes)])
    spec.add_key(name="start", qpos=qpos.tolist(), mpos=_mocap_positions(scene, episodes))
    return spec


def _mocap_positions(scene, episodes) -> list[float]:
    mpos = np.zeros((scene.model.nmocap, 3))
    for i, episode in enumerate(episodes):
        mpos[scene.goal_mocap_of[i]] = episode.goal
    if len(scene.mover_mocap):
        mpos[scene.mover_mocap] = scene.movers.reset()
    return mpos.ravel().tolist()


def export_assets(root: str | Path = ASSETS) -> list[Path]:
    """Regenerate the committed exports: the UAV, a mover and one scene per Table III permutation."""
    root = Path(root)
    written = [write_spec(uav_spec(), root / "uav", "uav"), write_spec(mover_spec(), root / "mover", "mover")]
    for index, name in enumerate(n for n in PERMUTATIONS if n.startswith("perm")):
        cfg = permutation_config(name)
        written.append(
            write_spec(
                scene_spec(cfg.scene, seed=index, target_distance=cfg.target_distance), root / "scenes" / name, "scene"
            )
        )
    return written


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m uav_mujoco.export", description=__doc__, formatter_class=HelpFormatter)
    what = p.add_mutually_exclusive_group(required=True)
    what.add_argument("--permutation", choices=sorted(PERMUTATIONS), help="a Table III permutation")
    what.add_argument("--kind", choices=SCENE_KINDS, help="a scene kind")
    what.add_argument("--uav", action="store_true", help="the UAV model alone")
    what.add_argument("--mover", action="store_true", help="the moving-drone model alone")
    what.add_argument("--assets", action="store_true", help="regenerate the committed assets/ folder")
    p.add_argument("--movers", type=int, default=0, help="moving drones (with --kind)")
    p.add_argument("--seed", type=int, default=0, help="layout seed")
    p.add_argument(
        "--uavs",
        type=int,
        default=1,
        help="learning UAVs in the scene (with --permutation or --kind): UAV i's body, joints and actuators are "
        "uav_i, uav_i_x, uav_i_vx (UAV 0's: uav, uav_x, uav_vx)",
    )
    p.add_argument("--out", type=Path, help="output folder (all but --assets)")
    return p


def main(argv: list[str] | None = None) -> int:
    parser = _parser()
    args = parser.parse_args(argv)
    if not args.assets and args.out is None:
        parser.error("--out is required (the folder to write)")
    try:
        if args.assets:
            written = export_assets()
        elif args.uav:
            written = [write_spec(uav_spec(), args.out, "uav")]
        elif args.mover:
            written = [write_spec(mover_spec(), args.out, "mover")]
        elif args.permutation:
            env_cfg = permutation_config(args.permutation)
            scene = replace(env_cfg.scene, n_uavs=args.uavs)
            written = [write_spec(scene_spec(scene, args.seed, env_cfg.target_distance), args.out, "scene")]
        else:
            if args.movers < 0:
                parser.error(f"--movers={args.movers} is invalid: must be >= 0")
            cfg = SceneConfig(kind=args.kind, n_movers=args.movers, n_uavs=args.uavs)
            written = [write_spec(scene_spec(cfg, args.seed), args.out, "scene")]
    except ConfigError as error:
        parser.error(str(error))
    for path in written:
        print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
