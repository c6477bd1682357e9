"""Compiled kernels of the scene (numba): layout placement, mover plans and motion, and the refit of the
world body's bounding-volume tree when a reused model is re-posed.

Each computes what the Python reference in ``layout``, ``movers``, ``build`` or ``reuse`` computes,
drawing the same random numbers (``tests/lattice/test_kernels.py``); ``lattice.compiled.kernels`` switches.
"""

from __future__ import annotations

import numba
import numpy as np

from uav_mujoco.lattice.kernels import grow_box


@numba.njit(cache=True)
def first_fit(lo, hi, placed_lo, placed_hi, area_lo, area_hi, gap) -> int:
    """``layout._Placer._first_fit``: the first candidate (lo, hi of shape (candidates, parts, 3)) whose parts
    lie inside the area (x, y) and keep ``gap`` from every placed bound on some axis; -1 if none."""
    for c in range(lo.shape[0]):
        ok = True
        for p in range(lo.shape[1]):
            for a in range(2):
                if lo[c, p, a] < area_lo[a] or hi[c, p, a] > area_hi[a]:
                    ok = False
            if not ok:
                break
            for q in range(placed_lo.shape[0]):
                clash = True
                for a in range(3):
                    if not (lo[c, p, a] < placed_hi[q, a] + gap and placed_lo[q, a] < hi[c, p, a] + gap):
                        clash = False
                        break
                if clash:
                    ok = False
                    break
            if not ok:
                break
        if ok:
            return c
    return -1


@numba.njit(cache=True)
def advance_movers(pos, vel, lo, hi, speed, target, phase, centre, radius, bounce, orbit, waypoint, dt):
    """``movers.MoverSet``'s three motion models for ``dt`` seconds, in place (the same operations);
    returns which waypoint movers arrived (the caller draws their next targets)."""
    for o in range(len(orbit)):
        m = orbit[o]
        omega = speed[m] / max(radius[m], 1e-9) if radius[m] > 1e-9 else 0.0
        phase[o] = phase[o] + omega * dt
        pos[m, 0] = centre[m, 0] + radius[m] * np.cos(phase[o])
        pos[m, 1] = centre[m, 1] + radius[m] * np.sin(phase[o])
    for m in bounce:
        for a in range(3):
            p = pos[m, a] + vel[m, a] * dt
            v = vel[m, a]
            over, under = p > hi[m, a], p < lo[m, a]
            if over:
                p = 2 * hi[m, a] - p
            if under:
                p = 2 * lo[m, a] - p
            if over or under:
                v = -v
            pos[m, a] = min(max(p, lo[m, a]), hi[m, a])
            vel[m, a] = v
    arrived = np.zeros(len(waypoint), dtype=np.bool_)
    for w in range(len(waypoint)):
        m = waypoint[w]
        d0, d1, d2 = target[w, 0] - pos[m, 0], target[w, 1] - pos[m, 1], target[w, 2] - pos[m, 2]
        dist = np.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
        step = speed[m] * dt
        if dist <= step:
            arrived[w] = True
            pos[m, 0], pos[m, 1], pos[m, 2] = target[w, 0], target[w, 1], target[w, 2]
        else:
            scale = step / max(dist, 1e-12)
            pos[m, 0], pos[m, 1], pos[m, 2] = pos[m, 0] + d0 * scale, pos[m, 1] + d1 * scale, pos[m, 2] + d2 * scale
    return arrived


@numba.njit(cache=True)
def mover_region(table, cells, rng, origin, voxel, radius, orbit, max_cells, cap):
    """``scene._plan_mover``'s search for a mover's free box (up to 30 grown boxes, the widest kept for an
    orbit): (lo, hi) of the region its centre may take."""
    best_lo, best_hi = np.zeros(3), np.zeros(3)
    best_width = -np.inf
    for _ in range(30):
        lo_idx, hi_idx = grow_box(table, cells[rng.integers(0, len(cells))], rng, max_cells)
        lo = origin + lo_idx * voxel + radius
        hi = origin + (hi_idx + 1) * voxel - radius
        width = min(min(hi[0] - lo[0], cap[0]), min(hi[1] - lo[1], cap[1]))
        if width > best_width:
            best_lo, best_hi, best_width = lo, hi, width
        if not orbit or min(hi[0] - lo[0], hi[1] - lo[1]) >= 1.0:
            break
    return best_lo, best_hi


@numba.njit(cache=True)
def plan_movers(table, cells, rng, origin, voxel, radius, orbit, speed_lo, speed_hi, max_cells, cap):
    """``scene._plan_mover`` for every mover in one call, drawing from ``rng`` in the same order: per mover
    (speed, region lo, region hi, start) as rows of ``out`` (n, 10); returns (out, index of the first
    mover without a free region or -1)."""
    n = len(orbit)
    out = np.zeros((n, 10))
    for m in range(n):
        speed = rng.uniform(speed_lo, speed_hi)
        lo, hi = mover_region(table, cells, rng, origin, voxel, radius, orbit[m], max_cells, cap)
        for a in range(3):
            if hi[a] < lo[a] - 1e-9:
                return out, m
        hi = np.maximum(hi, lo)
        if orbit[m]:
            z = rng.uniform(lo[2], hi[2])
            lo[2], hi[2] = z, z
            r = min(hi[0] - lo[0], hi[1] - lo[1]) / 2
            start = (lo + hi) / 2
            start[0] += r
        else:
            start = lo + rng.random(3) * (hi - lo)
        out[m, 0] = speed
        out[m, 1:4] = lo
        out[m, 4:7] = hi
        out[m, 7:10] = start
    return out, -1


@numba.njit(cache=True)
def refit_tree(aabb, child, slot, centre, half) -> None:
    """Refit a body's bounding-volume tree in place: leaf ``n`` with ``slot[n] >= 0`` takes the box
    (``centre``, ``half``)[slot[n]], other leaves keep theirs, every inner node becomes the union of its
    two children (children follow their parent in MuJoCo's node order)."""
    for n in range(len(aabb) - 1, -1, -1):
        a, b = child[n, 0], child[n, 1]
        if a < 0:
            s = slot[n]
            if s >= 0:
                aabb[n, :3] = centre[s]
                aabb[n, 3:] = half[s]
            continue
        for k in range(3):
            lo = min(aabb[a, k] - aabb[a, 3 + k], aabb[b, k] - aabb[b, 3 + k])
            hi = max(aabb[a, k] + aabb[a, 3 + k], aabb[b, k] + aabb[b, 3 + k])
            aabb[n, k] = (lo + hi) / 2
            aabb[n, 3 + k] = (hi - lo) / 2
