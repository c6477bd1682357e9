"""Procedural scenes on ``mujoco.MjSpec``: arena, static obstacles, moving drones, the UAV and a goal marker.

``build_scene(config, rng)`` is a pure function of the config and the injected generator: the same
config and seed give an identical model. Elements have stable names by kind (``wall_3``, ``pillar_0``,
``floating_1``, ``tunnel_0_roof``, ``mover_2``, ``boundary_0``). ``build_scene(config, rng, reuse=...)``
draws the same scene into one model compiled once (``scene_reuse``): what the env does at every reset.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from uav_mujoco.errors import LayoutError
from uav_mujoco.lattice.compiled import kernels
from uav_mujoco.lattice.grid import VoxelGrid
from uav_mujoco.lattice.occupancy import collision_geoms, rasterise
from uav_mujoco.lattice.planning import largest_component
from uav_mujoco.lattice.regions import box_is_free, summed_volume
from uav_mujoco.scene.config import SceneConfig
from uav_mujoco.scene.fleet import add_fleet, fleet_handles
from uav_mujoco.scene.layout import Primitive, generate_layout
from uav_mujoco.scene.movers import MoverPlan, MoverSet
from uav_mujoco.scene.uav_body import UAV_BODY, add_mover, add_uav, configure_physics

if TYPE_CHECKING:
    from uav_mujoco.scene.reuse import ReusedModel

KIND_NONE, KIND_STATIC, KIND_DYNAMIC, KIND_UAV = 0, 1, 2, 3
CONNECTED_SHARE = 0.95
"""A layout is kept when its largest connected free region holds this share of the free voxels."""
LAYOUT_ATTEMPTS = 20
_OBSTACLE_RGBA = {
    "wall": [0.55, 0.6, 0.7, 1.0],
    "pillar": [0.45, 0.5, 0.45, 1.0],
    "floating": [0.6, 0.45, 0.6, 1.0],
    "tunnel": [0.5, 0.45, 0.35, 1.0],
}


@dataclass
class Scene:
    """A built scene and the handles the later layers need."""

    config: SceneConfig
    _spec: mujoco.MjSpec
    model: mujoco.MjModel
    grid: VoxelGrid
    occupied: np.ndarray
    """Static occupancy of ``grid`` (ray cast from the compiled model, see ``occupancy``)."""
    free_region: np.ndarray
    """The largest connected region of free voxels: starts and goals are drawn from it."""
    elements: dict[str, str]
    """Geom name -> element kind ('arena', 'wall', 'pillar', 'floating', 'tunnel', 'mover')."""
    movers: MoverSet
    uav_body: int
    uav_geom: int
    uav_qpos: np.ndarray
    """qpos addresses of the UAV's x, y, z slide joints."""
    uav_dof: np.ndarray
    static_geoms: np.ndarray
    mover_geoms: np.ndarray
    mover_mocap: np.ndarray
    goal_mocap: int
    geom_kind: np.ndarray
    """Per geom: KIND_STATIC, KIND_DYNAMIC (movers), KIND_UAV (every UAV's collision sphere) or KIND_NONE
    (visual geoms)."""
    uav_bodies: np.ndarray
    """Body ids of the ``config.n_uavs`` UAVs, UAV 0 first (``uav_body``)."""
    uav_geoms: np.ndarray
    """Collision geom id of each UAV."""
    uav_qpos_of: np.ndarray
    """(n_uavs, 3) qpos addresses of each UAV's slide joints (row 0 is ``uav_qpos``)."""
    uav_origin_of: np.ndarray
    """(n_uavs, 3) where each UAV is at qpos 0 (its body's position: the origin for UAV 0, its parking
    position outside the arena for the others); a UAV's position is its qpos plus this."""
    uav_dof_of: np.ndarray
    """(n_uavs, 3) dof addresses of each UAV's slide joints."""
    uav_ctrl_of: np.ndarray
    """(n_uavs, 3) ctrl indices of each UAV's velocity actuators (row 0 is 0, 1, 2)."""
    goal_mocap_of: np.ndarray
    """Mocap index of each UAV's goal marker (``goal`` for UAV 0, ``goal_1`` ... for the others)."""
    layout: tuple[Primitive, ...] = ()
    """The static obstacles, as drawn."""
    _reuse: ReusedModel | None = field(default=None, repr=False)

    @property
    def spec(self) -> mujoco.MjSpec:
        """The scene's MjSpec (a reused model's spec is brought to this scene's layout when read)."""
        if self._reuse is not None:
            return self._reuse.sync_spec(self.layout, [p.start for p in self.movers.plans])
        return self._spec

    def __getstate__(self) -> dict:
        """Pickle and deepcopy support: an ``MjSpec`` cannot be pickled, so it travels as its MJCF text
        and in-memory assets and is parsed again on load (the compiled model travels as it is)."""
        spec = self.spec
        state = self.__dict__.copy()
        del state["_spec"]
        state["_reuse"] = None
        state["_spec_xml"] = spec.to_xml()
        state["_spec_assets"] = {name: bytes(data) for name, data in spec.assets.items()}
        return state

    def __setstate__(self, state: dict) -> None:
        state = dict(state)
        xml, assets = state.pop("_spec_xml"), state.pop("_spec_assets")
        state["_spec"] = mujoco.MjSpec.from_string(xml, assets=assets)
        self.__dict__.update(state)


def build_scene(config: SceneConfig, rng: np.random.Generator, reuse: ReusedModel | None = None) -> Scene:
    """Build and compile one random scene of ``config``; raises LayoutError if no connected layout is found.

    With ``reuse`` (a ``scene_reuse.ReusedModel`` of the same config) the layout is written into that
    model, compiled once, instead of a new one: the same scene (layout, occupancy, movers) for the same
    generator, in a fraction of the time."""
    grid = VoxelGrid.covering(
        (-config.arena_size[0] / 2, -config.arena_size[1] / 2, 0.0),
        (config.arena_size[0] / 2, config.arena_size[1] / 2, config.arena_size[2]),
        config.voxel_size,
    )
    failure = "its free volume was never connected"
    for _ in range(LAYOUT_ATTEMPTS):
        try:
            layout = generate_layout(config, rng)
        except LayoutError as error:
            failure = str(error)
            continue
        if reuse is None:
            spec = make_spec(config, layout)
            model = spec.compile()
            data = mujoco.MjData(model)
            mujoco.mj_kinematics(model, data)
            handles = _handles(config, model, layout)
        else:
            spec, model, data = reuse.place(layout, make_spec)
            if reuse.handles is None:  # derived once, from the model's first compile
                reuse.handles = _handles(config, model, layout)
            handles = reuse.handles
        static_geoms = handles["static_geoms"]
        occupied = rasterise(model, data, static_geoms, grid)
        free = ~occupied
        region = largest_component(free)
        if region.sum() >= CONNECTED_SHARE * free.sum():
            break
    else:
        raise LayoutError(
            f"no usable layout in {LAYOUT_ATTEMPTS} attempts ({failure}): lower the obstacle "
            f"counts or sizes of SceneConfig(kind={config.kind!r})"
        )
    free_cells = np.argwhere(region)
    table = summed_volume(region)
    plans = _plan_movers(config, grid, table, free_cells, rng)
    movers = MoverSet(plans, seed=int(rng.integers(2**31)))
    model.body_pos[handles["mover_bodies"]] = np.array([plan.start for plan in plans], dtype=float).reshape(-1, 3)
    if reuse is None:
        for i, plan in enumerate(plans):
            spec.body(f"mover_{i}").pos = list(plan.start)
    return Scene(
        config=config,
        _spec=spec,
        model=model,
        grid=grid,
        occupied=occupied,
        free_region=region,
        movers=movers,
        layout=tuple(layout),
        _reuse=reuse,
        **{k: v for k, v in handles.items() if k != "mover_bodies"},
    )


def _handles(config: SceneConfig, model: mujoco.MjModel, layout: list[Primitive]) -> dict:
    """What a scene derives from its compiled model alone: ids, geom kinds, element names."""
    uav_body = model.body(UAV_BODY).id
    static_geoms, _ = collision_geoms(model, exclude_body=uav_body)
    elements = {p.name: p.kind for p in layout}
    elements.update({f"boundary_{i}": "arena" for i in range(4)})
    elements.update({"floor": "arena", "ceiling": "arena"})
    mover_geoms = np.array([model.geom(f"mover_{i}").id for i in range(config.n_movers)], dtype=int)
    mover_bodies = np.array([model.body(f"mover_{i}").id for i in range(config.n_movers)], dtype=int)
    elements.update({f"mover_{i}": "mover" for i in range(config.n_movers)})
    geom_kind = np.zeros(model.ngeom, dtype=np.int8)
    geom_kind[static_geoms] = KIND_STATIC
    geom_kind[mover_geoms] = KIND_DYNAMIC
    fleet = fleet_handles(config, model)
    geom_kind[fleet["uav_geoms"]] = KIND_UAV
    return dict(
        elements=elements,
        uav_body=uav_body,
        uav_geom=int(fleet["uav_geoms"][0]),
        uav_qpos=fleet["uav_qpos_of"][0],
        uav_dof=fleet["uav_dof_of"][0],
        **fleet,
        static_geoms=static_geoms,
        mover_geoms=mover_geoms,
        mover_bodies=mover_bodies,
        mover_mocap=model.body_mocapid[mover_bodies].astype(int),
        goal_mocap=int(model.body_mocapid[model.body("goal").id]),
        geom_kind=geom_kind,
    )


def make_spec(config: SceneConfig, layout: list[Primitive]) -> mujoco.MjSpec:
    spec = mujoco.MjSpec()
    spec.modelname = f"uav_nav_{config.kind}"
    configure_physics(spec, config.timestep)
    spec.visual.global_.offwidth = 1280
    spec.visual.global_.offheight = 960
    spec.visual.headlight.ambient = [0.35, 0.35, 0.35]
    _add_arena(spec, config)
    for p in layout:
        _add_primitive(spec, p)
    add_uav(spec, config.uav, pos=(0.0, 0.0, 0.0))
    for i in range(config.n_movers):
        add_mover(spec, i, config.mover_radius, pos=(0.0, 0.0, config.arena_size[2] / 2))
    goal = spec.worldbody.add_body(name="goal", mocap=True, pos=[0, 0, config.arena_size[2] / 2])
    goal.add_geom(
        default=spec.find_default("visual"),
        name="goal_marker",
        type=mujoco.mjtGeom.mjGEOM_SPHERE,
        size=[0.15, 0, 0],
        rgba=[0.9, 0.1, 0.1, 0.8],
    )
    add_fleet(spec, config)
    return spec


def _add_arena(spec: mujoco.MjSpec, config: SceneConfig) -> None:
    sx, sy, sz = config.arena_size
    t = 0.1
    spec.add_texture(
        name="grid",
        type=mujoco.mjtTexture.mjTEXTURE_2D,
        builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER,
        rgb1=[0.25, 0.28, 0.32],
        rgb2=[0.32, 0.35, 0.4],
        width=256,
        height=256,
    )
    spec.add_material(name="floor", textures=["", "grid"], texrepeat=[sx, sy], texuniform=False)
    world = spec.worldbody
    box = mujoco.mjtGeom.mjGEOM_BOX
    world.add_geom(name="floor", type=box, pos=[0, 0, -t / 2], size=[sx / 2 + t, sy / 2 + t, t / 2], material="floor")
    world.add_geom(
        name="ceiling",
        type=box,
        pos=[0, 0, sz + t / 2],
        size=[sx / 2 + t, sy / 2 + t, t / 2],
        rgba=[0.8, 0.85, 0.9, 0.05],
    )
    sides = [
        ((sx / 2 + t / 2, 0), (t / 2, sy / 2)),
        ((-sx / 2 - t / 2, 0), (t / 2, sy / 2)),
        ((0, sy / 2 + t / 2), (sx / 2, t / 2)),
        ((0, -sy / 2 - t / 2), (sx / 2, t / 2)),
    ]
    for i, ((x, y), (hx, hy)) in enumerate(sides):
        world.add_geom(
            name=f"boundary_{i}", type=box, pos=[x, y, sz / 2], size=[hx, hy, sz / 2], rgba=[0.8, 0.85, 0.9, 0.12]
        )
    world.add_light(
        name="sun",
        pos=[0, 0, sz + 3],
        dir=[0.2, 0.3, -1],
        type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL,
        diffuse=[0.6, 0.6, 0.6],
        castshadow=False,
    )
    world.add_camera(name="overview", pos=[0, -1.15 * sy, 1.1 * max(sx, sy)], xyaxes=[1, 0, 0, 0, 0.7, 0.7], fovy=55)


def _add_primitive(spec: mujoco.MjSpec, p: Primitive) -> None:
    shape = mujoco.mjtGeom.mjGEOM_BOX if p.shape == "box" else mujoco.mjtGeom.mjGEOM_CYLINDER
    quat = [np.cos(p.yaw / 2), 0, 0, np.sin(p.yaw / 2)]
    spec.worldbody.add_geom(
        name=p.name, type=shape, pos=list(p.pos), size=list(p.size), quat=quat, rgba=_OBSTACLE_RGBA[p.kind]
    )


_MAX_CELLS = (8, 8, 5)
"""Largest mover region in voxels per axis."""
_EXTENT_CAP = (4.0, 4.0, 2.0)


def _plan_movers(
    config: SceneConfig, grid: VoxelGrid, table: np.ndarray, cells: np.ndarray, rng: np.random.Generator, compiled=True
) -> list[MoverPlan]:
    """Every mover's plan (``_plan_mover``), in one call of ``scene.kernels.plan_movers`` where numba is
    installed: numba's Generator draws from ``rng``'s state what NumPy draws, so both give the same plans."""
    fast = kernels() if compiled else None
    if fast is None:
        return [_plan_mover(config, grid, table, cells, i, rng) for i in range(config.n_movers)]
    motions = [config.mover_motions[i % len(config.mover_motions)] for i in range(config.n_movers)]
    rows, failed = fast.plan_movers(
        table, cells, rng, grid.lo, grid.voxel, config.mover_radius, np.array([m == "orbit" for m in motions]),
        *config.mover_speed_range, np.array(_MAX_CELLS), np.array(_EXTENT_CAP),
    )  # fmt: skip
    if failed >= 0:
        raise LayoutError(f"no free region for mover {failed}: lower SceneConfig.mover_radius or obstacle counts")
    return [
        MoverPlan(motion, tuple(row[1:4]), tuple(row[4:7]), float(row[0]), tuple(row[7:10]))
        for motion, row in zip(motions, rows.tolist())
    ]


def _plan_mover(
    config: SceneConfig, grid: VoxelGrid, table: np.ndarray, cells: np.ndarray, index: int, rng: np.random.Generator
) -> MoverPlan:
    """A motion model and a free box region for mover ``index``; its sphere stays inside free voxels."""
    motion = config.mover_motions[index % len(config.mover_motions)]
    speed = float(rng.uniform(*config.mover_speed_range))
    r = config.mover_radius
    best = None
    origin = grid.lo
    for _ in range(30):
        lo_idx, hi_idx = _grow_box(table, cells[rng.integers(len(cells))], rng, compiled=False)
        lo = origin + lo_idx * grid.voxel + r
        hi = origin + (hi_idx + 1) * grid.voxel - r
        extent = np.minimum(hi - lo, _EXTENT_CAP)
        if best is None or extent[:2].min() > best[2][:2].min():
            best = (lo, hi, extent)
        if motion != "orbit" or min(hi[:2] - lo[:2]) >= 1.0:
            break
    if best is None or np.any(best[1] < best[0] - 1e-9):
        raise LayoutError(f"no free region for mover {index}: lower SceneConfig.mover_radius or obstacle counts")
    lo, hi, _ = best
    hi = np.maximum(hi, lo)
    if motion == "orbit":
        z = float(rng.uniform(lo[2], hi[2]))
        lo, hi = np.array([lo[0], lo[1], z]), np.array([hi[0], hi[1], z])
        radius = min(hi[:2] - lo[:2]) / 2
        centre = (lo + hi) / 2
        start = centre + np.array([radius, 0.0, 0.0])
    else:
        start = lo + rng.random(3) * (hi - lo)
    return MoverPlan(motion, tuple(lo.tolist()), tuple(hi.tolist()), speed, tuple(start.tolist()))


def _grow_box(table: np.ndarray, seed, rng: np.random.Generator, max_cells=_MAX_CELLS, compiled: bool = True):
    """Grow an all-free box of voxels from ``seed``; returns inclusive (lo, hi) indices.

    Rounds try the six faces in a random order; the compiled ``lattice.kernels.grow_box`` and the Python
    loop below draw the same orders and grow the same box."""
    fast = kernels() if compiled else None
    if fast is not None:
        return fast.grow_box(table, np.array(seed, dtype=np.int64), rng, np.asarray(max_cells, dtype=np.int64))
    shape = tuple(n - 1 for n in table.shape)
    lo, hi = [int(v) for v in seed], [int(v) for v in seed]
    grew = True
    while grew:
        grew = False
        for face in rng.permutation(6).tolist():
            axis, upward = divmod(face, 2)
            if hi[axis] - lo[axis] + 1 >= max_cells[axis]:
                continue
            new_lo, new_hi = list(lo), list(hi)
            if upward:
                new_hi[axis] += 1
            else:
                new_lo[axis] -= 1
            if new_lo[axis] < 0 or new_hi[axis] >= shape[axis]:
                continue
            if box_is_free(table, new_lo, new_hi):
                lo, hi, grew = new_lo, new_hi, True
    return np.array(lo), np.array(hi)
