"""Offscreen preview of a scene as a PNG from the overview camera.

python -m uav_mujoco.preview --kind static --movers 4 --seed 0 --out outputs/previews/static.png
"""

from __future__ import annotations

import argparse
import io
import sys
from pathlib import Path

import imageio.v3 as iio
import mujoco
import numpy as np

from uav_mujoco.atomic import write_bytes_atomic
from uav_mujoco.cli_help import HelpFormatter
from uav_mujoco.env.spawn import free_point_near
from uav_mujoco.errors import ConfigError
from uav_mujoco.gl import RenderingUnavailable, fast_render_flags, make_renderer
from uav_mujoco.paths import PREVIEWS
from uav_mujoco.scene.build import Scene, build_scene
from uav_mujoco.scene.config import SCENE_KINDS, SceneConfig


def render_scene(
    scene: Scene, width: int = 960, height: int = 720, camera: str = "overview", uav_pos=None
) -> np.ndarray:
    """An RGB frame of ``scene`` (movers at their start positions, the UAV at ``uav_pos``)."""
    model = scene.model
    data = mujoco.MjData(model)
    if len(scene.mover_mocap):
        data.mocap_pos[scene.mover_mocap] = scene.movers.reset()
    if uav_pos is not None:
        data.qpos[scene.uav_qpos] = uav_pos
    mujoco.mj_forward(model, data)
    with make_renderer(model, height, width) as renderer:
        renderer.update_scene(data, camera=camera)
        fast_render_flags(renderer.scene)
        return renderer.render().copy()


def save_png(frame: np.ndarray, path: str | Path) -> Path:
    buf = io.BytesIO()
    iio.imwrite(buf, frame, extension=".png")
    write_bytes_atomic(path, buf.getvalue())
    return Path(path)


PREVIEW_UAV = (0.0, 0.0, 1.0)
"""Where a preview puts the UAV: the free voxel nearest to this point (never inside or touching a wall)."""


def preview_frame(scene: Scene, width: int = 960, height: int = 720) -> np.ndarray:
    """The overview of ``scene`` with the UAV at the free voxel nearest to ``PREVIEW_UAV``."""
    return render_scene(scene, width, height, uav_pos=free_point_near(scene, PREVIEW_UAV))


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m uav_mujoco.preview", description=__doc__, formatter_class=HelpFormatter)
    p.add_argument("--kind", choices=SCENE_KINDS, default="static", help="scene kind")
    p.add_argument("--movers", type=int, default=0, help="moving drones")
    p.add_argument("--seed", type=int, default=0, help="layout seed")
    p.add_argument("--width", type=int, default=960, help="image width in pixels")
    p.add_argument("--height", type=int, default=720, help="image height in pixels")
    p.add_argument("--out", type=Path, default=None, help=f"PNG path (none: {PREVIEWS}/preview_<kind>.png)")
    args = p.parse_args(argv)
    try:
        scene = build_scene(SceneConfig(kind=args.kind, n_movers=args.movers), np.random.default_rng(args.seed))
    except ConfigError as error:
        p.error(str(error))
    if not (16 <= args.width <= 4096 and 16 <= args.height <= 4096):
        p.error(f"--width/--height={args.width}x{args.height} is invalid: each must be in [16, 4096]")
    try:
        frame = preview_frame(scene, args.width, args.height)
    except RenderingUnavailable as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    print(save_png(frame, args.out or PREVIEWS / f"preview_{args.kind}.png"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
