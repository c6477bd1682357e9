"""Ray-cast voxelisation of MuJoCo geoms on a world-aligned lattice.

Definition of an occupied voxel (used everywhere in the package): a voxel is occupied when one of the
vertical sample lines over its footprint meets a geom inside the voxel's height. The sample lines stand
on a lattice of spacing ``voxel / lines_per_voxel`` that includes the voxel edges (a line on an edge
counts for the voxels on both sides), plus one line through the centre of the geom's bounding box, so
that geoms thinner than the lattice spacing are still found. Along each line the geom's extent is found
by two rays, one cast down from above the geom and one cast up from below it, so the test works for every
geom type MuJoCo can ray-cast (primitives with ``mju_rayGeom``, meshes with ``mj_rayMesh``); for a
non-convex mesh the span between the two hits is filled, which matches MuJoCo's convex-hull collision.

For boxes, spheres and cylinders, the same vertical rays are intersected in numpy, vectorised over all
lines of the geom (the slab and quadric tests ``mju_rayGeom`` performs; ``tests/lattice/test_occupancy.py``
checks the two paths agree); every other geom type goes through MuJoCo's ray functions one line at a time.
"""

from __future__ import annotations

import mujoco
import numpy as np

from uav_mujoco.lattice.compiled import kernels
from uav_mujoco.lattice.grid import VoxelGrid

_DOWN = np.array([0.0, 0.0, -1.0])
_UP = np.array([0.0, 0.0, 1.0])
_EPS = 1e-9


def _ray_function(model: mujoco.MjModel, data: mujoco.MjData, geom_id: int):
    geom_type = int(model.geom_type[geom_id])
    if geom_type == mujoco.mjtGeom.mjGEOM_MESH:
        return lambda pnt, vec: mujoco.mj_rayMesh(model, data, geom_id, pnt, vec)
    if geom_type == mujoco.mjtGeom.mjGEOM_HFIELD:
        return lambda pnt, vec: mujoco.mj_rayHfield(model, data, geom_id, pnt, vec)
    pos = data.geom_xpos[geom_id].copy()
    mat = data.geom_xmat[geom_id].copy()
    size = model.geom_size[geom_id].copy()
    return lambda pnt, vec: mujoco.mju_rayGeom(pos, mat, size, pnt, vec, geom_type)


def voxelise(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    geom_ids,
    grid: VoxelGrid,
    lines_per_voxel: int = 2,
    bounds: tuple[np.ndarray, np.ndarray] | None = None,
    mujoco_rays: bool = False,
) -> np.ndarray:
    """Indices (n, 3) of the lattice voxels the geoms occupy (may repeat), within ``bounds`` (default: grid).

    Indices are in ``grid``'s frame and may lie outside ``grid.shape`` when ``bounds`` reach beyond it.
    Boxes, spheres and cylinders are intersected in numpy, all their lines at once; ``mujoco_rays=True``
    sends every geom through MuJoCo's ray functions instead.
    """
    ids = np.asarray(geom_ids, dtype=int).reshape(-1)
    if not len(ids):
        return _NO_CELLS
    b_lo, b_hi = (grid.lo, grid.hi) if bounds is None else bounds
    lo, hi = world_aabbs(model, data, ids)
    lo_c, hi_c = np.maximum(lo, b_lo), np.minimum(hi, b_hi)
    keep = np.all(lo_c < hi_c, axis=1)
    spacing = grid.voxel / lines_per_voxel
    types = model.geom_type[ids]
    columns = []
    for geom_type in np.unique(types[keep]).tolist():
        chosen = np.flatnonzero(keep & (types == geom_type))
        gx, gy, owner = _lattice_lines(
            lo_c[chosen], hi_c[chosen], 0.5 * (lo[chosen] + hi[chosen]), grid.origin, spacing
        )
        if geom_type in _VECTORISED and not mujoco_rays:
            g = ids[chosen][owner]
            z_lo, z_hi = _VECTORISED[geom_type](
                gx, gy, data.geom_xpos[g], data.geom_xmat[g].reshape(-1, 3, 3), model.geom_size[g]
            )
            columns.append((gx, gy, z_lo, z_hi))
            continue
        for n, c in enumerate(chosen.tolist()):
            mine = owner == n
            ray = _ray_function(model, data, int(ids[c]))
            columns.append(
                (gx[mine], gy[mine]) + _spans_by_mujoco(ray, gx[mine], gy[mine], lo[c, 2] - 0.05, hi[c, 2] + 0.05)
            )
    if not columns:
        return _NO_CELLS
    gx, gy, z_lo, z_hi = (np.concatenate([c[n] for c in columns]) for n in range(4))
    return _column_cells(grid, gx, gy, np.maximum(z_lo, b_lo[2]), np.minimum(z_hi, b_hi[2]))


def world_aabbs(model: mujoco.MjModel, data: mujoco.MjData, ids: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World-frame axis-aligned bounds (lo, hi), each (n, 3), of geoms at their current poses."""
    rot = data.geom_xmat[ids].reshape(-1, 3, 3)
    centre = data.geom_xpos[ids] + np.einsum("nij,nj->ni", rot, model.geom_aabb[ids, :3])
    half = np.einsum("nij,nj->ni", np.abs(rot), model.geom_aabb[ids, 3:])
    return centre - half, centre + half


def _axis_lines(lo: np.ndarray, hi: np.ndarray, centre: np.ndarray, origin: float, spacing: float):
    """Per geom: lattice coordinates within [lo, hi] plus the geom's centre if it lies there;
    (n, K+1) values and validity."""
    first = np.ceil((lo - origin) / spacing - _EPS)
    count = (np.floor((hi - origin) / spacing + _EPS) - first + 1).astype(int).clip(min=0)
    k = np.arange(max(int(count.max()), 0) + 1)
    coords = origin + spacing * (first[:, None] + k)
    valid = k < count[:, None]
    coords[:, -1] = centre
    valid[:, -1] = (centre >= lo) & (centre <= hi)
    return coords, valid


def _lattice_lines(lo: np.ndarray, hi: np.ndarray, centre: np.ndarray, origin, spacing: float):
    """Vertical sample lines (x, y, owner) over each geom's clipped bounds: the lattice plus its centre."""
    xs, vx = _axis_lines(lo[:, 0], hi[:, 0], centre[:, 0], origin[0], spacing)
    ys, vy = _axis_lines(lo[:, 1], hi[:, 1], centre[:, 1], origin[1], spacing)
    n, kx, ky = len(lo), xs.shape[1], ys.shape[1]
    valid = (vx[:, :, None] & vy[:, None, :]).ravel()
    gx = np.broadcast_to(xs[:, :, None], (n, kx, ky)).ravel()[valid]
    gy = np.broadcast_to(ys[:, None, :], (n, kx, ky)).ravel()[valid]
    owner = np.repeat(np.arange(n), kx * ky)[valid]
    return gx, gy, owner


def _column_cells(grid: VoxelGrid, gx, gy, z_lo, z_hi) -> np.ndarray:
    """Voxels of the z spans [z_lo, z_hi] on the vertical lines (gx, gy)."""
    hit = z_hi > z_lo
    if not hit.any():
        return _NO_CELLS
    gx, gy, z_lo, z_hi = gx[hit], gy[hit], z_lo[hit], z_hi[hit]
    voxel, origin = grid.voxel, grid.origin
    k0 = np.floor((z_lo - origin[2]) / voxel + _EPS).astype(int)
    k1 = np.ceil((z_hi - origin[2]) / voxel - _EPS).astype(int)
    i_a, i_b = _cells_of_lines(gx, origin[0], voxel)
    j_a, j_b = _cells_of_lines(gy, origin[1], voxel)
    spans = np.empty((4, len(gx), 4), dtype=int)
    spans[:, :, 0] = (i_a, i_a, i_b, i_b)
    spans[:, :, 1] = (j_a, j_b, j_a, j_b)
    spans[:, :, 2] = k0
    spans[:, :, 3] = k1
    return _expand_spans(spans.reshape(-1, 4))


def _spans_by_mujoco(ray, gx, gy, bottom: float, top: float) -> tuple[np.ndarray, np.ndarray]:
    """Per vertical line: the hit from above and the hit from below, through MuJoCo's ray functions."""
    z_lo = np.full(len(gx), np.inf)
    z_hi = np.full(len(gx), -np.inf)
    from_above = np.array([0.0, 0.0, top])
    from_below = np.array([0.0, 0.0, bottom])
    for n, (x, y) in enumerate(zip(gx.tolist(), gy.tolist())):
        from_above[0] = from_below[0] = x
        from_above[1] = from_below[1] = y
        down = ray(from_above, _DOWN)
        if down < 0:
            continue
        up = ray(from_below, _UP)
        z_hi[n] = top - down
        # no hit from below: a plane or height field, solid all the way down
        z_lo[n] = bottom + up if up >= 0 else -np.inf
    return z_lo, z_hi


def _local(gx, gy, pos, rot):
    """Line origins (at z = geom centre) and the world +z direction, in each line's geom frame."""
    offset = np.stack([gx - pos[:, 0], gy - pos[:, 1], np.zeros_like(gx)], axis=1)
    return np.einsum("ni,nij->nj", offset, rot), rot[:, 2, :]


def _slab(o, d, half, t_lo, t_hi):
    """Intersect [t_lo, t_hi] with {t : |o + t d| <= half} (all arrays per line)."""
    flat = np.abs(d) < 1e-12
    safe = np.where(flat, 1.0, d)
    t1, t2 = (-half - o) / safe, (half - o) / safe
    t_lo = np.where(flat, t_lo, np.maximum(t_lo, np.minimum(t1, t2)))
    t_hi = np.where(flat, t_hi, np.minimum(t_hi, np.maximum(t1, t2)))
    outside = flat & (np.abs(o) > half)
    return np.where(outside, np.inf, t_lo), np.where(outside, -np.inf, t_hi)


def _box_spans(gx, gy, pos, rot, size):
    """Slab test of vertical lines against oriented boxes: the z span inside (empty when lo > hi)."""
    o, d = _local(gx, gy, pos, rot)
    t_lo = np.full(len(gx), -np.inf)
    t_hi = np.full(len(gx), np.inf)
    for a in range(3):
        t_lo, t_hi = _slab(o[:, a], d[:, a], size[:, a], t_lo, t_hi)
    return pos[:, 2] + t_lo, pos[:, 2] + t_hi


def _sphere_spans(gx, gy, pos, rot, size):
    r2 = size[:, 0] ** 2 - (gx - pos[:, 0]) ** 2 - (gy - pos[:, 1]) ** 2
    half = np.where(r2 > 0, np.sqrt(np.maximum(r2, 0.0)), -1.0)
    return pos[:, 2] - half, pos[:, 2] + half


def _cylinder_spans(gx, gy, pos, rot, size):
    """Vertical lines against oriented cylinders (radius size[0], half-length size[1] along local z)."""
    o, d = _local(gx, gy, pos, rot)
    t_lo, t_hi = _slab(o[:, 2], d[:, 2], size[:, 1], np.full(len(gx), -np.inf), np.full(len(gx), np.inf))
    # the side: (ox + t dx)^2 + (oy + t dy)^2 <= r^2
    a = d[:, 0] ** 2 + d[:, 1] ** 2
    c = o[:, 0] ** 2 + o[:, 1] ** 2 - size[:, 0] ** 2
    axial = a < 1e-12
    safe_a = np.where(axial, 1.0, a)
    b = o[:, 0] * d[:, 0] + o[:, 1] * d[:, 1]
    disc = b * b - a * c
    root = np.sqrt(np.maximum(disc, 0.0))
    s_lo = np.where(axial, np.where(c <= 0, -np.inf, np.inf), (-b - root) / safe_a)
    s_hi = np.where(axial, np.where(c <= 0, np.inf, -np.inf), (-b + root) / safe_a)
    miss = ~axial & (disc < 0)
    s_lo, s_hi = np.where(miss, np.inf, s_lo), np.where(miss, -np.inf, s_hi)
    return pos[:, 2] + np.maximum(t_lo, s_lo), pos[:, 2] + np.minimum(t_hi, s_hi)


_VECTORISED = {
    int(mujoco.mjtGeom.mjGEOM_BOX): _box_spans,
    int(mujoco.mjtGeom.mjGEOM_SPHERE): _sphere_spans,
    int(mujoco.mjtGeom.mjGEOM_CYLINDER): _cylinder_spans,
}


def _cells_of_lines(coords: np.ndarray, origin: float, voxel: float) -> tuple[np.ndarray, np.ndarray]:
    """Voxel indices (first, second) along one axis of each sample line; a line on an edge has two."""
    u = (coords - origin) / voxel
    nearest = np.round(u)
    on_edge = np.abs(u - nearest) < 1e-7
    first = np.where(on_edge, nearest - 1, np.floor(u)).astype(int)
    second = np.where(on_edge, nearest, np.floor(u)).astype(int)
    return first, second


_NO_CELLS = np.zeros((0, 3), dtype=int)


def _expand_spans(s: np.ndarray) -> np.ndarray:
    """(i, j, k0, k1) column spans -> (n, 3) voxel indices with k in [k0, k1) (duplicates possible)."""
    lengths = s[:, 3] - s[:, 2]
    rows = np.repeat(np.arange(len(s)), lengths)
    k = s[rows, 2] + (np.arange(len(rows)) - np.repeat(np.cumsum(lengths) - lengths, lengths))
    cells = np.empty((len(rows), 3), dtype=int)
    cells[:, :2] = s[rows, :2]
    cells[:, 2] = k
    return cells


_BLOCK = np.stack(np.meshgrid(*(np.arange(-1, 2),) * 3, indexing="ij"), axis=-1).reshape(-1, 3)


def sphere_voxels(centres: np.ndarray, radius: float, grid: VoxelGrid, lines_per_voxel: int = 2) -> np.ndarray:
    """The voxels of spheres of one ``radius`` <= one voxel, by the same line rule as :func:`voxelise`.

    Tests each voxel of the 3x3x3 block around every centre against the sample lines of its footprint
    (edges included, with the sphere's centre coordinates added on each axis), all spheres at once.
    """
    c = np.asarray(centres, dtype=float).reshape(-1, 3)
    if not len(c):
        return _NO_CELLS
    v, o = grid.voxel, grid.lo
    cells = np.floor((c - o) / v).astype(int)[:, None, :] + _BLOCK  # (n, 27, 3)
    corner = o + cells * v
    t = np.arange(lines_per_voxel + 1) * (v / lines_per_voxel)
    offsets = []
    for a in range(2):  # lattice lines of the footprint, then the sphere's centre line if inside it
        lattice = (corner[..., a, None] + t) - c[:, None, a, None]  # (n, 27, s+1)
        inside = (c[:, None, a] >= corner[..., a]) & (c[:, None, a] <= corner[..., a] + v)
        offsets.append(np.concatenate([lattice, np.where(inside, 0.0, np.inf)[..., None]], axis=2))
    dx, dy = offsets
    rho2 = (dx[..., :, None] ** 2 + dy[..., None, :] ** 2).reshape(len(c), 27, -1)
    r2 = radius * radius - rho2
    half = np.sqrt(np.maximum(r2, 0.0))
    z_lo, z_hi = c[:, None, 2, None] - half, c[:, None, 2, None] + half
    k0 = np.floor((z_lo - o[2]) / v + _EPS)
    k1 = np.ceil((z_hi - o[2]) / v - _EPS)
    k = cells[..., 2, None]
    hit = ((r2 > 0) & (k0 <= k) & (k < k1)).any(axis=2)
    return cells[hit]


def rasterise(
    model: mujoco.MjModel, data: mujoco.MjData, geom_ids, grid: VoxelGrid, lines_per_voxel: int = 2
) -> np.ndarray:
    """Boolean occupancy (grid.shape) of the given geoms at their current poses.

    Boxes and cylinders go through the compiled kernel ``lattice.kernels.raster_primitives`` where numba is
    installed (the same line rule and operations; ``tests/lattice/test_kernels.py`` compares them), the rest
    through :func:`voxelise`."""
    occupied = np.zeros(grid.shape, dtype=bool)
    ids = np.asarray(geom_ids, dtype=int).reshape(-1)
    fast = kernels()
    if fast is not None and len(ids):
        types = model.geom_type[ids]
        is_box = types == mujoco.mjtGeom.mjGEOM_BOX
        mine = is_box | (types == mujoco.mjtGeom.mjGEOM_CYLINDER)
        done = ids[mine]
        lo, hi = world_aabbs(model, data, done)
        fast.raster_primitives(
            occupied,
            is_box[mine],
            data.geom_xpos[done],
            data.geom_xmat[done],
            model.geom_size[done],
            lo,
            hi,
            0.5 * (lo + hi),
            grid.lo,
            grid.hi,
            grid.voxel,
            grid.voxel / lines_per_voxel,
        )
        ids = ids[~mine]
    cells = voxelise(model, data, ids, grid, lines_per_voxel)
    cells = cells[grid.contains_index(cells)]
    occupied[cells[:, 0], cells[:, 1], cells[:, 2]] = True
    return occupied


def collision_geoms(model: mujoco.MjModel, exclude_body: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(static, dynamic) ids of the geoms that collide, without the geoms of ``exclude_body``'s subtree.

    Static geoms belong to bodies welded to the world; dynamic ones to mocap bodies or jointed bodies.
    """
    static: list[int] = []
    dynamic: list[int] = []
    excluded = set()
    if exclude_body is not None:
        excluded = {b for b in range(model.nbody) if _in_subtree(model, b, exclude_body)}
    for g in range(model.ngeom):
        body = int(model.geom_bodyid[g])
        if body in excluded or (model.geom_contype[g] == 0 and model.geom_conaffinity[g] == 0):
            continue
        if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_PLANE and body == 0:
            static.append(g)
            continue
        (dynamic if _moves(model, body) else static).append(g)
    return np.asarray(static, dtype=int), np.asarray(dynamic, dtype=int)


def _in_subtree(model: mujoco.MjModel, body: int, root: int) -> bool:
    while body > 0:
        if body == root:
            return True
        body = int(model.body_parentid[body])
    return root == 0


def _moves(model: mujoco.MjModel, body: int) -> bool:
    while body > 0:
        if model.body_mocapid[body] >= 0 or model.body_jntnum[body] > 0:
            return True
        body = int(model.body_parentid[body])
    return False
