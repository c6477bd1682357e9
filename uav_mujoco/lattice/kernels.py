"""Compiled kernels of the lattice (numba): A*, labelling of face-connected free regions, box growth,
and rasterising primitives and spheres into voxel layers.

They compute exactly what the pure-Python references beside their callers compute (``planning``,
``regions``, ``occupancy``, the sensor's mover layer), the same float operations in the same order
(``tests/lattice/test_kernels.py`` and ``tests/lattice/test_planning.py`` compare them), so results do not depend on
whether numba is installed. numba compiles them at first use and caches the machine code next to this
file (``cache=True``); ``lattice.compiled.kernels`` is the one switch between them and Python.
"""

from __future__ import annotations

import heapq
import math

import numba
import numpy as np

from uav_mujoco.lattice.regions import box_is_free

_SQ2, _SQ3 = math.sqrt(2.0), math.sqrt(3.0)


@numba.njit(cache=True)
def _free_box(free, i0, j0, k0, di, dj, dk) -> bool:
    """Every voxel of the bounding box of the move (di, dj, dk) from (i0, j0, k0) is free (and inside)."""
    ni, nj, nk = free.shape
    i1, j1, k1 = i0 + di, j0 + dj, k0 + dk
    if i1 < 0 or i1 >= ni or j1 < 0 or j1 >= nj or k1 < 0 or k1 >= nk:
        return False
    for i in range(min(i0, i1), max(i0, i1) + 1):
        for j in range(min(j0, j1), max(j0, j1) + 1):
            for k in range(min(k0, k1), max(k0, k1) + 1):
                if not free[i, j, k]:
                    return False
    return True


@numba.njit(cache=True)
def _octile(i, j, k, gi, gj, gk) -> float:
    a, b, c = abs(i - gi), abs(j - gj), abs(k - gk)
    # sorted ascending, as the reference's sorted()
    if a > b:
        a, b = b, a
    if b > c:
        b, c = c, b
    if a > b:
        a, b = b, a
    return (_SQ3 - _SQ2) * a + (_SQ2 - 1.0) * b + c


@numba.njit(cache=True)
def astar(free, offsets, costs, start, goal) -> np.ndarray:
    """Optimal path (n, 3) of voxel indices from ``start`` to ``goal``; an empty (0, 3) array if none.

    ``free`` is a boolean (ni, nj, nk) grid; ``offsets`` (26, 3) and ``costs`` (26,) are ``planning``'s
    moves in its order, so ties break as in the reference implementation."""
    ni, nj, nk = free.shape
    n = ni * nj * nk
    s = (start[0] * nj + start[1]) * nk + start[2]
    g = (goal[0] * nj + goal[1]) * nk + goal[2]
    gi, gj, gk = goal[0], goal[1], goal[2]
    g_cost = np.full(n, np.inf)
    parent = np.full(n, -1, dtype=np.int64)
    closed = np.zeros(n, dtype=np.bool_)
    g_cost[s] = 0.0
    heap = [(_octile(start[0], start[1], start[2], gi, gj, gk), 0.0, s)]
    while len(heap):
        _, _, cur = heapq.heappop(heap)
        if closed[cur]:
            continue
        if cur == g:
            length = 1
            node = g
            while parent[node] != -1:
                node = parent[node]
                length += 1
            path = np.empty((length, 3), dtype=np.int64)
            node = g
            for m in range(length - 1, -1, -1):
                path[m, 0] = node // (nj * nk)
                path[m, 1] = (node // nk) % nj
                path[m, 2] = node % nk
                node = parent[node]
            return path
        closed[cur] = True
        i, j, k = cur // (nj * nk), (cur // nk) % nj, cur % nk
        base = g_cost[cur]
        for d in range(offsets.shape[0]):
            di, dj, dk = offsets[d, 0], offsets[d, 1], offsets[d, 2]
            if not _free_box(free, i, j, k, di, dj, dk):
                continue
            nxt = ((i + di) * nj + (j + dj)) * nk + (k + dk)
            new = base + costs[d]
            if new < g_cost[nxt] - 1e-12:
                g_cost[nxt] = new
                parent[nxt] = cur
                heapq.heappush(heap, (new + _octile(i + di, j + dj, k + dk, gi, gj, gk), -new, nxt))
    return np.empty((0, 3), dtype=np.int64)


@numba.njit(cache=True)
def largest_region(free) -> np.ndarray:
    """The largest face-connected region of ``free`` (the first in C order among equally large ones)."""
    ni, nj, nk = free.shape
    n = ni * nj * nk
    flat = free.ravel()
    label = np.zeros(n, dtype=np.int32)
    stack = np.empty(n, dtype=np.int64)
    best_label, best_size, current = 0, 0, 0
    for seed in range(n):
        if not flat[seed] or label[seed]:
            continue
        current += 1
        label[seed] = current
        size, top = 0, 0
        stack[0] = seed
        top = 1
        while top:
            top -= 1
            c = stack[top]
            size += 1
            i, j, k = c // (nj * nk), (c // nk) % nj, c % nk
            for axis in range(3):
                for step in (-1, 1):
                    a, b, e = i, j, k
                    if axis == 0:
                        a += step
                    elif axis == 1:
                        b += step
                    else:
                        e += step
                    if a < 0 or a >= ni or b < 0 or b >= nj or e < 0 or e >= nk:
                        continue
                    q = (a * nj + b) * nk + e
                    if flat[q] and not label[q]:
                        label[q] = current
                        stack[top] = q
                        top += 1
        if size > best_size:
            best_size, best_label = size, current
    out = np.zeros(n, dtype=np.bool_)
    if best_label:
        for c in range(n):
            out[c] = label[c] == best_label
    return out.reshape(free.shape)


_box_is_free = numba.njit(cache=True)(box_is_free)


@numba.njit(cache=True)
def grow_round(table, lo, hi, order, max_cells) -> bool:
    """One round of ``scene._grow_box``: try the six faces in ``order``, growing ``lo``/``hi`` in place
    by one voxel wherever the grown box stays free; True when a face grew."""
    grew = False
    new_lo = lo.copy()
    new_hi = hi.copy()
    for face in order:
        axis, upward = face // 2, face % 2
        if hi[axis] - lo[axis] + 1 >= max_cells[axis]:
            continue
        new_lo[:] = lo
        new_hi[:] = hi
        if upward:
            new_hi[axis] += 1
        else:
            new_lo[axis] -= 1
        if new_lo[axis] < 0 or new_hi[axis] >= table.shape[axis] - 1:
            continue
        if _box_is_free(table, new_lo, new_hi):
            lo[:] = new_lo
            hi[:] = new_hi
            grew = True
    return grew


@numba.njit(cache=True)
def _cell_pair(coord, origin, voxel):
    """``occupancy._cells_of_lines`` for one coordinate: the voxel(s) a sample line falls in."""
    u = (coord - origin) / voxel
    nearest = np.floor(u + 0.5)
    if abs(u - nearest) < 1e-7:
        return int(nearest) - 1, int(nearest)
    f = int(np.floor(u))
    return f, f


@numba.njit(cache=True)
def _slab(o, d, half, t_lo, t_hi):
    if abs(d) < 1e-12:
        if abs(o) > half:
            return np.inf, -np.inf
        return t_lo, t_hi
    t1, t2 = (-half - o) / d, (half - o) / d
    return max(t_lo, min(t1, t2)), min(t_hi, max(t1, t2))


@numba.njit(cache=True)
def _span(is_box, x, y, pos, rot, size):
    """z span of the vertical line (x, y) inside a box or a cylinder (``occupancy._box_spans`` and
    ``_cylinder_spans``, the same operations); empty when lo >= hi."""
    a0, a1 = x - pos[0], y - pos[1]
    o0 = a0 * rot[0, 0] + a1 * rot[1, 0]
    o1 = a0 * rot[0, 1] + a1 * rot[1, 1]
    o2 = a0 * rot[0, 2] + a1 * rot[1, 2]
    d0, d1, d2 = rot[2, 0], rot[2, 1], rot[2, 2]
    if is_box:
        t_lo, t_hi = _slab(o0, d0, size[0], -np.inf, np.inf)
        t_lo, t_hi = _slab(o1, d1, size[1], t_lo, t_hi)
        t_lo, t_hi = _slab(o2, d2, size[2], t_lo, t_hi)
        return pos[2] + t_lo, pos[2] + t_hi
    t_lo, t_hi = _slab(o2, d2, size[1], -np.inf, np.inf)
    a = d0 * d0 + d1 * d1
    c = o0 * o0 + o1 * o1 - size[0] * size[0]
    if a < 1e-12:
        s_lo, s_hi = (-np.inf, np.inf) if c <= 0 else (np.inf, -np.inf)
    else:
        b = o0 * d0 + o1 * d1
        disc = b * b - a * c
        if disc < 0:
            s_lo, s_hi = np.inf, -np.inf
        else:
            root = np.sqrt(disc)
            s_lo, s_hi = (-b - root) / a, (-b + root) / a
    return pos[2] + max(t_lo, s_lo), pos[2] + min(t_hi, s_hi)


@numba.njit(cache=True)
def _axis_coords(lo, hi, centre, origin, spacing):
    first = np.ceil((lo - origin) / spacing - 1e-9)
    count = max(int(np.floor((hi - origin) / spacing + 1e-9) - first + 1), 0)
    inside = centre >= lo and centre <= hi
    coords = np.empty(count + (1 if inside else 0))
    for k in range(count):
        coords[k] = origin + spacing * (first + k)
    if inside:
        coords[count] = centre
    return coords


@numba.njit(cache=True)
def raster_primitives(occupied, is_box, xpos, xmat, size, lo, hi, centre, grid_lo, grid_hi, voxel, spacing):
    """Mark in ``occupied`` the voxels of boxes and cylinders by ``occupancy.voxelise``'s line rule.

    Per geom: ``is_box`` (else a cylinder), world pose (``xpos``, ``xmat`` as (n, 9)), MuJoCo size, and its
    world bounds ``lo``/``hi`` (n, 3) with their centre."""
    ni, nj, nk = occupied.shape
    for g in range(len(is_box)):
        l0, l1, l2 = max(lo[g, 0], grid_lo[0]), max(lo[g, 1], grid_lo[1]), max(lo[g, 2], grid_lo[2])
        h0, h1, h2 = min(hi[g, 0], grid_hi[0]), min(hi[g, 1], grid_hi[1]), min(hi[g, 2], grid_hi[2])
        if not (l0 < h0 and l1 < h1 and l2 < h2):
            continue
        xs = _axis_coords(l0, h0, centre[g, 0], grid_lo[0], spacing)
        ys = _axis_coords(l1, h1, centre[g, 1], grid_lo[1], spacing)
        rot = xmat[g].reshape(3, 3)
        for x in xs:
            ia, ib = _cell_pair(x, grid_lo[0], voxel)
            for y in ys:
                z_lo, z_hi = _span(is_box[g], x, y, xpos[g], rot, size[g])
                z_lo, z_hi = max(z_lo, grid_lo[2]), min(z_hi, grid_hi[2])
                if not z_hi > z_lo:
                    continue
                ja, jb = _cell_pair(y, grid_lo[1], voxel)
                k0 = max(int(np.floor((z_lo - grid_lo[2]) / voxel + 1e-9)), 0)
                k1 = min(int(np.ceil((z_hi - grid_lo[2]) / voxel - 1e-9)), nk)
                for i in (ia, ib):
                    if i < 0 or i >= ni:
                        continue
                    for j in (ja, jb):
                        if j < 0 or j >= nj:
                            continue
                        for k in range(k0, k1):
                            occupied[i, j, k] = True


@numba.njit(cache=True)
def _line_offset(a, lines, corner, centre, step, voxel) -> float:
    """Offset from a sphere's centre of sample line ``a`` along one side of a voxel: the lattice lines
    first, then the centre's own line when it falls on the voxel; nan when there is no such line."""
    if a <= lines:
        return (corner + a * step) - centre
    if centre >= corner and centre <= corner + voxel:
        return 0.0
    return np.nan


@numba.njit(cache=True)
def sphere_layer(layer, centres, radius, origin, voxel, lines, first) -> None:
    """Mark in ``layer`` (a window whose first voxel is lattice index ``first``) the voxels of equal spheres
    by ``occupancy.sphere_voxels``'s line rule and operations (the 3x3x3 block around each centre)."""
    n = layer.shape[0]
    step = voxel / lines
    for s in range(centres.shape[0]):
        cx, cy, cz = centres[s, 0], centres[s, 1], centres[s, 2]
        base = np.floor((centres[s] - origin) / voxel)
        for di in range(-1, 2):
            for dj in range(-1, 2):
                for dk in range(-1, 2):
                    i, j, k = int(base[0]) + di, int(base[1]) + dj, int(base[2]) + dk
                    wi, wj, wk = i - first[0], j - first[1], k - first[2]
                    if wi < 0 or wi >= n or wj < 0 or wj >= n or wk < 0 or wk >= n or layer[wi, wj, wk]:
                        continue
                    x0, y0 = origin[0] + i * voxel, origin[1] + j * voxel
                    hit = False
                    for a in range(lines + 2):
                        dx = _line_offset(a, lines, x0, cx, step, voxel)
                        if np.isnan(dx):
                            continue
                        for b in range(lines + 2):
                            dy = _line_offset(b, lines, y0, cy, step, voxel)
                            if np.isnan(dy):
                                continue
                            r2 = radius * radius - (dx * dx + dy * dy)
                            if r2 <= 0:
                                continue
                            half = np.sqrt(r2)
                            k0 = np.floor((cz - half - origin[2]) / voxel + 1e-9)
                            k1 = np.ceil((cz + half - origin[2]) / voxel - 1e-9)
                            if k0 <= k and k < k1:
                                hit = True
                                break
                        if hit:
                            break
                    if hit:
                        layer[wi, wj, wk] = 1


@numba.njit(cache=True)
def grow_box(table, seed, rng, max_cells):
    """``scene._grow_box``: rounds of :func:`grow_round` in orders drawn from ``rng`` (numba's Generator
    draws what NumPy's draws, from the same state)."""
    lo = seed.copy()
    hi = seed.copy()
    while grow_round(table, lo, hi, rng.permutation(6), max_cells):
        pass
    return lo, hi
