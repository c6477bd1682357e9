"""Offscreen rendering of an env's state: cameras and overlays drawn into the scene (videos: ``videos``).

Rendering is apart from ``env.step``: a ``RolloutRenderer`` reads an env's state after each step. The
overlays are extra geoms added to the renderer's scene after ``update_scene``: the goal region (a
translucent sphere of radius ``goal_epsilon``), the flown trail, the UAV's current local voxel map
(translucent boxes, one per vertical run of occupied voxels; static voxels blue, mover voxels orange; voxels
outside the arena are not drawn) and optionally the A* path.

The chase camera keeps the UAV in view: a ray cast from the UAV back to the camera pulls the camera in
when a static obstacle or an arena wall lies between them, and voxel boxes on the line of sight are left
out (``uav_pixels`` measures what is seen).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from uav_mujoco.errors import check_choice, check_int_range
from uav_mujoco.gl import fast_render_flags, make_renderer

CAMERAS = {"chase": "uav_chase", "overview": "overview", "fpv": "uav_fpv"}
_STATIC_RGBA = np.array([0.35, 0.55, 0.95, 0.18], dtype=np.float32)
_MOVER_RGBA = np.array([1.0, 0.55, 0.1, 0.45], dtype=np.float32)
_WIRE_RGBA = np.array([0.35, 0.55, 0.95, 1.0], dtype=np.float32)
_TRAIL_RGBA = np.array([0.2, 0.9, 0.3, 0.9], dtype=np.float32)
_PATH_RGBA = np.array([0.95, 0.9, 0.2, 0.8], dtype=np.float32)
_GOAL_RGBA = np.array([1.0, 0.15, 0.15, 0.5], dtype=np.float32)
IDENTITY = np.eye(3).ravel()
"""The rotation matrix of an unrotated decoration geom (mjv_initGeom's mat)."""
_STATIC_GROUP = np.array([1, 0, 0, 0, 0, 0], dtype=np.uint8)
"""Geom group of the static obstacles and the arena walls: what the chase camera must not sit behind."""
_CAMERA_MARGIN = 0.15
_CAMERA_MIN_DISTANCE = 0.35


@dataclass(frozen=True)
class Overlays:
    """Which overlays to draw."""

    goal: bool = True
    trail: bool = True
    voxels: bool = True
    astar: bool = False
    max_voxels: int = 1500
    """Most voxel boxes drawn per frame."""
    voxel_style: str = "translucent"
    """'translucent' boxes, or 'wire': static voxels as box outlines (faster on a software renderer;
    mover voxels stay translucent)."""

    def __post_init__(self) -> None:
        check_choice("Overlays", "voxel_style", self.voxel_style, ("translucent", "wire"))
        check_int_range("Overlays", "max_voxels", self.max_voxels, 0)


class RolloutRenderer:
    """Renders an env's current state with overlays; one per env, closed with ``close()`` or ``with``."""

    def __init__(
        self, env, width: int = 640, height: int = 480, camera: str = "chase", overlays: Overlays = Overlays()
    ):
        if camera not in CAMERAS:
            raise ValueError(f"camera={camera!r} is invalid: must be one of {', '.join(CAMERAS)}")
        self.env = env.unwrapped
        self.width, self.height, self.camera, self.overlays = width, height, camera, overlays
        self._renderer = None
        self._model = None
        self._trail: list[np.ndarray] = []
        self._eye: np.ndarray | None = None
        self.added_geoms = 0
        self._boxes: tuple | None = None
        self.hidden_boxes = 0
        """Voxel boxes of the last frame left out because they lay between the chase camera and the UAV."""

    def reset_trail(self) -> None:
        self._trail = []

    def frame(self) -> np.ndarray:
        env = self.env
        if env.data is None:
            raise RuntimeError("render after env.reset(): the env has no state yet")
        r = self._renderer
        if r is None or self._model is not env.scene.model:
            self.close()
            r = self._renderer = make_renderer(env.scene.model, self.height, self.width, max_geom=12000)
            self._model = env.scene.model
            self._trail = []
        position = env.data.qpos[env.scene.uav_qpos].copy()
        if not self._trail or np.linalg.norm(position - self._trail[-1]) > 1e-3:
            self._trail.append(position)
        r.update_scene(env.data, camera=CAMERAS[self.camera])
        fast_render_flags(r.scene)
        self._eye = self._keep_in_view(r.scene, position) if self.camera == "chase" else None
        before = r.scene.ngeom
        self._draw(r.scene)
        self.added_geoms = r.scene.ngeom - before
        return r.render().copy()

    def uav_pixels(self, threshold: int = 24) -> int:
        """Pixels of the last frame that show the UAV: those that change by more than ``threshold`` (of 255)
        when its visual mesh is made invisible in the same scene, overlays included."""
        r = self._renderer
        if r is None:
            raise RuntimeError("uav_pixels() after frame()")
        geom = mujoco.mj_name2id(self._model, mujoco.mjtObj.mjOBJ_GEOM, "uav_visual")
        mine = [
            g for g in r.scene.geoms[: r.scene.ngeom] if g.objtype == int(mujoco.mjtObj.mjOBJ_GEOM) and g.objid == geom
        ]
        seen = r.render().astype(np.int16)
        alphas = [float(g.rgba[3]) for g in mine]
        for g in mine:
            g.rgba[3] = 0.0
        try:
            hidden = r.render().astype(np.int16)
        finally:
            for g, alpha in zip(mine, alphas):
                g.rgba[3] = alpha
        return int(np.count_nonzero(np.abs(seen - hidden).max(axis=2) > threshold))

    # -- camera --------------------------------------------------------------------------------------
    def _keep_in_view(self, scene: mujoco.MjvScene, target: np.ndarray) -> np.ndarray:
        """Pull the chase camera in along its line of sight when a static obstacle (or the arena's walls)
        lies between it and the UAV: a ray cast from the UAV back to the camera. Returns the eye."""
        env = self.env
        eye = np.array(scene.camera[0].pos, dtype=float)
        offset = eye - target
        length = float(np.linalg.norm(offset))
        if length < 1e-9:
            return eye
        direction = offset / length
        hit = np.zeros(1, dtype=np.int32)
        distance = mujoco.mj_ray(self._model, env.data, target, direction, _STATIC_GROUP, 1, env.scene.uav_body, hit)
        if 0.0 <= distance < length + _CAMERA_MARGIN:
            eye = target + direction * max(_CAMERA_MIN_DISTANCE, distance - _CAMERA_MARGIN)
            for camera in scene.camera:  # both eyes of the (mono) stereo pair
                camera.pos[:] = eye
        return eye

    # -- overlays ------------------------------------------------------------------------------------
    def _draw(self, scene: mujoco.MjvScene) -> None:
        env, o = self.env, self.overlays
        if o.voxels:
            self._draw_voxels(scene)
        if o.astar and env.episode is not None:
            points = env.scene.grid.centre_of(np.asarray(env.episode.path))
            draw_polyline(scene, points, 0.025, _PATH_RGBA)
        if o.trail and len(self._trail) > 1:
            draw_polyline(scene, np.asarray(self._trail), 0.03, _TRAIL_RGBA)
        if o.goal and env.episode is not None:
            radius = [env.config.goal_epsilon, 0, 0]
            add_geom(scene, mujoco.mjtGeom.mjGEOM_SPHERE, radius, env.episode.goal, IDENTITY, _GOAL_RGBA)

    def voxel_cells(self) -> tuple[np.ndarray, np.ndarray]:
        """World centres of the local map's occupied voxels inside the arena (only the visible ones when
        the map has visibility on), and whether each is a mover."""
        env = self.env
        sensor, scene = env.sensor, env.scene
        first, occupied, movers = sensor.window(env.data)
        occluded = sensor.occluded(occupied)
        if occluded is not None:
            occupied = occupied * (1 - occluded)
        idx = np.argwhere(occupied)
        world = idx + first
        inside = scene.grid.contains_index(world)
        idx, world = idx[inside], world[inside]
        is_mover = (
            movers[idx[:, 0], idx[:, 1], idx[:, 2]].astype(bool)
            if movers is not None
            else np.zeros(len(idx), dtype=bool)
        )
        return scene.grid.centre_of(world), is_mover

    def voxel_boxes(self) -> list[tuple[np.ndarray, np.ndarray, bool]]:
        """(centre, half-size, is_mover) of one box per vertical run of occupied voxels of one kind."""
        centres, is_mover = self.voxel_cells()
        if not len(centres):
            return []
        v = self.env.scene.grid.voxel
        order = np.lexsort((centres[:, 2], centres[:, 1], centres[:, 0], is_mover))
        centres, is_mover = centres[order], is_mover[order]
        breaks = (
            np.flatnonzero(
                np.any(np.diff(centres[:, :2], axis=0) != 0, axis=1)
                | (np.diff(centres[:, 2]) > 1.5 * v)
                | (np.diff(is_mover.astype(int)) != 0)
            )
            + 1
        )
        boxes = []
        for run in np.split(np.arange(len(centres)), breaks)[: self.overlays.max_voxels]:
            lo, hi = centres[run[0]], centres[run[-1]]
            half = np.array([0.4 * v, 0.4 * v, 0.5 * (hi[2] - lo[2]) + 0.4 * v])
            boxes.append((0.5 * (lo + hi), half, bool(is_mover[run[0]])))
        return boxes

    def _draw_voxels(self, scene: mujoco.MjvScene) -> None:
        wire = self.overlays.voxel_style == "wire"
        key = (id(self.env.episode), self.env.steps_taken)
        if self._boxes is None or self._boxes[0] != key:  # the map changes once per step, as observed
            self._boxes = (key, self.voxel_boxes())
        boxes = self._boxes[1]
        self.hidden_boxes = 0
        if self._eye is not None:  # no overlay box between the camera and the UAV
            target = self.env.data.qpos[self.env.scene.uav_qpos]
            shown = [b for b in boxes if not _segment_hits_box(self._eye, target, b[0], b[1] + _UAV_HALF)]
            self.hidden_boxes, boxes = len(boxes) - len(shown), shown
        for centre, half, mover in boxes:
            if mover:
                add_geom(scene, mujoco.mjtGeom.mjGEOM_BOX, half, centre, IDENTITY, _MOVER_RGBA)
            elif wire:
                add_geom(scene, mujoco.mjtGeom.mjGEOM_LINEBOX, half, centre, IDENTITY, _WIRE_RGBA)
            else:
                add_geom(scene, mujoco.mjtGeom.mjGEOM_BOX, half, centre, IDENTITY, _STATIC_RGBA)

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
            self._model = None

    def __enter__(self) -> "RolloutRenderer":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def draw_polyline(scene: mujoco.MjvScene, points: np.ndarray, width: float, rgba) -> None:
    """Capsules along ``points`` (a flown trail, a planned path), as far as the scene has room."""
    for a, b in zip(points[:-1], points[1:]):
        if scene.ngeom >= scene.maxgeom or np.linalg.norm(b - a) < 1e-6:
            continue
        geom = scene.geoms[scene.ngeom]
        mujoco.mjv_initGeom(geom, mujoco.mjtGeom.mjGEOM_CAPSULE, np.zeros(3), np.zeros(3), IDENTITY, rgba)
        mujoco.mjv_connector(geom, mujoco.mjtGeom.mjGEOM_CAPSULE, width, a, b)
        scene.ngeom += 1


def add_geom(scene: mujoco.MjvScene, kind, size, pos, mat, rgba) -> None:
    """One overlay geom, where the scene has room."""
    if scene.ngeom >= scene.maxgeom:
        return
    mujoco.mjv_initGeom(
        scene.geoms[scene.ngeom],
        kind,
        np.asarray(size, float),
        np.asarray(pos, float),
        np.asarray(mat, float),
        np.asarray(rgba, np.float32),
    )
    scene.ngeom += 1


_UAV_HALF = 0.2
"""Margin around an overlay box for the line-of-sight test, about the UAV's visual half span."""


def _segment_hits_box(a: np.ndarray, b: np.ndarray, centre: np.ndarray, half: np.ndarray) -> bool:
    """Whether the segment a-b crosses the axis-aligned box (slab test)."""
    d = b - a
    lo, hi = centre - half - a, centre + half - a
    t0, t1 = 0.0, 1.0
    for axis in range(3):
        if abs(d[axis]) < 1e-12:
            if lo[axis] > 0.0 or hi[axis] < 0.0:
                return False
            continue
        near, far = sorted((lo[axis] / d[axis], hi[axis] / d[axis]))
        t0, t1 = max(t0, near), min(t1, far)
        if t0 > t1:
            return False
    return True
