"""An independent occupancy reference: dense point sampling with analytic point-in-geom tests."""

from __future__ import annotations

import mujoco
import numpy as np


def points_inside(model: mujoco.MjModel, data: mujoco.MjData, geom_id: int, points: np.ndarray) -> np.ndarray:
    """Which world points lie inside a geom (box, sphere, capsule, cylinder or convex mesh)."""
    rot = data.geom_xmat[geom_id].reshape(3, 3)
    local = (points - data.geom_xpos[geom_id]) @ rot
    size = model.geom_size[geom_id]
    kind = model.geom_type[geom_id]
    if kind == mujoco.mjtGeom.mjGEOM_BOX:
        return np.all(np.abs(local) <= size, axis=1)
    if kind == mujoco.mjtGeom.mjGEOM_SPHERE:
        return np.linalg.norm(local, axis=1) <= size[0]
    if kind == mujoco.mjtGeom.mjGEOM_CYLINDER:
        return (np.hypot(local[:, 0], local[:, 1]) <= size[0]) & (np.abs(local[:, 2]) <= size[1])
    if kind == mujoco.mjtGeom.mjGEOM_CAPSULE:
        z = np.clip(local[:, 2], -size[1], size[1])
        return np.linalg.norm(local - np.stack([0 * z, 0 * z, z], axis=1), axis=1) <= size[0]
    if kind == mujoco.mjtGeom.mjGEOM_MESH:
        mesh = model.geom_dataid[geom_id]
        v0, nv = model.mesh_vertadr[mesh], model.mesh_vertnum[mesh]
        f0, nf = model.mesh_faceadr[mesh], model.mesh_facenum[mesh]
        verts = model.mesh_vert[v0 : v0 + nv]
        faces = model.mesh_face[f0 : f0 + nf]
        a, b, c = verts[faces[:, 0]], verts[faces[:, 1]], verts[faces[:, 2]]
        normal = np.cross(b - a, c - a)
        outward = np.sign(np.einsum("ij,ij->i", normal, a - verts.mean(axis=0)))
        normal *= outward[:, None]
        return np.all(np.einsum("pfj,fj->pf", local[:, None, :] - a[None], normal) <= 1e-9, axis=1)
    raise NotImplementedError(int(kind))


def sampled_occupancy(model, data, geom_ids, lo_index, shape, grid, samples: int = 6) -> np.ndarray:
    """Fraction (shape) of each voxel's samples^3 stratified points that lie inside any of the geoms."""
    offsets = (np.arange(samples) + 0.5) / samples
    sub = np.stack(np.meshgrid(offsets, offsets, offsets, indexing="ij"), axis=-1).reshape(-1, 3)
    idx = np.stack(np.meshgrid(*(np.arange(n) for n in shape), indexing="ij"), axis=-1).reshape(-1, 3)
    points = grid.lo + (np.asarray(lo_index) + idx[:, None, :] + sub[None]) * grid.voxel
    flat = points.reshape(-1, 3)
    inside = np.zeros(len(flat), dtype=bool)
    for g in geom_ids:
        inside |= points_inside(model, data, int(g), flat)
    return inside.reshape(len(idx), len(sub)).mean(axis=1).reshape(shape)
