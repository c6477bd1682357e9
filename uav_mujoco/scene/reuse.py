"""One compiled model per scene configuration, its obstacle geoms re-posed for every new layout.

Compiling a fresh ``MjSpec`` for every episode costs milliseconds (spec build, compile, ``MjData``).
Every layout of a ``SceneConfig`` has the same obstacles by name and shape (``layout.generate_layout``
fixes the counts; only poses and sizes are drawn), so an env compiles its scene once and afterwards
writes each layout's poses and sizes into the model:

- ``geom_pos``, ``geom_quat`` (normalised as the compiler does), ``geom_size``;
- the bounding data the collision pipeline reads, ``geom_aabb`` and ``geom_rbound``, as the compiler
  computes them for boxes and cylinders;
- ``geom_sameframe`` is cleared once for the obstacles: a geom compiled at its body's origin would
  otherwise keep taking its pose from the body and never move;
- the world body's bounding-volume tree (``bvh_aabb``), which the collision mid-phase and ``mj_ray``
  use to cull geoms, is refitted: the obstacles' leaves take their new boxes and every inner node the
  union of its children (the compiler's boxes, recomputed; the tree's shape stays, so culling is a little
  looser but never misses a geom).

``tests/scene/test_scene_reuse.py`` checks these fields against a model compiled for the same layout and that
contacts follow re-posed obstacles (probe bodies collide at the new places, not at the old ones).
The spec is brought to the current layout only when it is read (export, pickling).
"""

from __future__ import annotations

import mujoco
import numpy as np

from uav_mujoco.lattice.compiled import kernels
from uav_mujoco.lattice.occupancy import world_aabbs
from uav_mujoco.scene.config import SceneConfig
from uav_mujoco.scene.layout import Primitive

_BOX, _CYLINDER = int(mujoco.mjtGeom.mjGEOM_BOX), int(mujoco.mjtGeom.mjGEOM_CYLINDER)


def _world_tree(model: mujoco.MjModel, geoms: np.ndarray) -> tuple[int, np.ndarray, np.ndarray]:
    """(first node, children (n, 2), slot per node: the index in ``geoms`` of a leaf's geom or -1) of the
    world body's bounding-volume tree."""
    start, count = int(model.body_bvhadr[0]), int(model.body_bvhnum[0])
    child = model.bvh_child[start : start + count].astype(np.int64)
    node_geom = model.bvh_nodeid[start : start + count] + model.body_geomadr[0]
    where = {int(g): i for i, g in enumerate(geoms)}
    slot = np.array([where.get(int(g), -1) if child[n, 0] < 0 else -1 for n, g in enumerate(node_geom)], dtype=np.int64)
    return start, child, slot


class ReusedModel:
    """The compiled model of one ``SceneConfig``, compiled from its first layout and re-posed afterwards."""

    def __init__(self, config: SceneConfig):
        self.config = config
        # None until the first layout compiles them (mujoco has no type information: any value type-checks)
        self.spec: mujoco.MjSpec = None
        self.model: mujoco.MjModel = None
        self.data: mujoco.MjData = None
        """Scratch data for the scene builder's kinematics (the env keeps its own)."""
        self.handles: dict | None = None
        """What ``scene`` derives once from the compiled model (ids, kinds); set by the scene builder."""
        self._names: tuple[str, ...] = ()
        self._geoms = np.zeros(0, dtype=int)
        self._cylinder = np.zeros(0, dtype=bool)
        self._spec_state: tuple | None = None
        self._tree: tuple = (0, np.zeros((0, 2), dtype=np.int64), np.zeros(0, dtype=np.int64))

    def place(self, layout: list[Primitive], make_spec) -> tuple[mujoco.MjSpec, mujoco.MjModel, mujoco.MjData]:
        """The model with ``layout``'s obstacles in place, kinematics done: (spec, model, data); the first
        layout compiles it, with ``make_spec(config, layout)``."""
        names = tuple(p.name for p in layout)
        compiled_now = self.model is None
        if compiled_now:
            self.spec = make_spec(self.config, layout)
            self.model = self.spec.compile()
            self.data = mujoco.MjData(self.model)
            self._names = names
            self._geoms = np.array([self.model.geom(n).id for n in names], dtype=int)
            self._cylinder = self.model.geom_type[self._geoms] == _CYLINDER
            self.model.geom_sameframe[self._geoms] = 0
            self._tree = _world_tree(self.model, self._geoms)
        elif names != self._names:
            raise ValueError(
                f"layout elements {names} differ from the compiled model's {self._names}: a reused model "
                "needs the same obstacles in every layout (build with build_scene(config, rng) instead)"
            )
        else:
            self._write(layout)
        mujoco.mj_kinematics(self.model, self.data)
        if not compiled_now:  # a fresh compile built the tree for this layout
            self._refit_tree()
        return self.spec, self.model, self.data

    def _refit_tree(self) -> None:
        start, child, slot = self._tree
        aabb = self.model.bvh_aabb[start : start + len(child)]
        lo, hi = world_aabbs(self.model, self.data, self._geoms)
        centre, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
        fast = kernels()
        if fast is not None:
            fast.refit_tree(aabb, child, slot, centre, half)
            return
        for n in range(len(child) - 1, -1, -1):
            a, b = child[n]
            if a < 0:
                if slot[n] >= 0:
                    aabb[n] = np.concatenate([centre[slot[n]], half[slot[n]]])
                continue
            box_lo = np.minimum(aabb[a, :3] - aabb[a, 3:], aabb[b, :3] - aabb[b, 3:])
            box_hi = np.maximum(aabb[a, :3] + aabb[a, 3:], aabb[b, :3] + aabb[b, 3:])
            aabb[n] = np.concatenate([(box_lo + box_hi) / 2, (box_hi - box_lo) / 2])

    def _write(self, layout: list[Primitive]) -> None:
        m, ids, cyl = self.model, self._geoms, self._cylinder
        if not len(layout):
            return
        pos = np.array([p.pos for p in layout], dtype=float)
        size = np.array([p.size for p in layout], dtype=float)
        yaw = np.array([p.yaw for p in layout], dtype=float)
        quat = np.zeros((len(layout), 4))
        quat[:, 0], quat[:, 3] = np.cos(yaw / 2), np.sin(yaw / 2)
        quat /= np.sqrt((quat * quat).sum(axis=1))[:, None]
        half = size.copy()
        half[cyl, 1] = size[cyl, 0]
        half[cyl, 2] = size[cyl, 1]
        size[cyl, 2] = 0.0
        m.geom_pos[ids] = pos
        m.geom_quat[ids] = quat
        m.geom_size[ids] = size
        m.geom_aabb[ids, :3] = 0.0
        m.geom_aabb[ids, 3:] = half
        m.geom_rbound[ids] = np.where(cyl, np.hypot(size[:, 0], size[:, 1]), np.sqrt((half * half).sum(axis=1)))

    def sync_spec(self, layout, mover_starts) -> mujoco.MjSpec:
        """The spec with ``layout``'s obstacles and the movers' start positions written in (done when read)."""
        state = (tuple(layout), tuple(mover_starts))
        if self._spec_state != state:
            spec = self.spec
            for p in layout:
                geom = spec.geom(p.name)
                geom.pos = list(p.pos)
                geom.size = list(p.size)
                geom.quat = [np.cos(p.yaw / 2), 0, 0, np.sin(p.yaw / 2)]
            for i, start in enumerate(mover_starts):
                spec.body(f"mover_{i}").pos = list(start)
            self._spec_state = state
        return self.spec

    def __getstate__(self) -> dict:
        """A copy starts empty and compiles its own model at its first layout (an MjSpec cannot be copied)."""
        return {"config": self.config}

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(ReusedModel(state["config"]).__dict__)
