"""Grid planning on the global occupancy grid: 3D A* (26-neighbourhood), connectivity and clearance.

A move from a voxel to one of its 26 neighbours is allowed only when every voxel of the move's bounding
box is free (no corner cutting), so a path between voxel centres keeps at least half a voxel from every
occupied voxel. Step costs are 1, sqrt(2) and sqrt(3) voxels; the heuristic is the exact 3D octile
distance, which is admissible and consistent, so the returned length is optimal on the grid.

The search and the labelling of connected regions run as compiled kernels (``lattice.kernels``, numba)
where numba is installed; the Python code here is the reference they are tested against and the
fallback without numba (see ``compiled``).
"""

from __future__ import annotations

import functools
import heapq
import itertools
import math

import numpy as np

from uav_mujoco.lattice.compiled import kernels

OFFSETS = np.array([d for d in itertools.product((-1, 0, 1), repeat=3) if d != (0, 0, 0)], dtype=int)
COSTS = np.sqrt(np.abs(OFFSETS).sum(axis=1))
_SQ2, _SQ3 = math.sqrt(2.0), math.sqrt(3.0)


def octile(a, b) -> float:
    """Exact 26-neighbourhood distance (in voxels) between two indices on an empty grid."""
    d = sorted(abs(int(x) - int(y)) for x, y in zip(a, b))
    return (_SQ3 - _SQ2) * d[0] + (_SQ2 - 1.0) * d[1] + d[2]


def _shift(a: np.ndarray, offset) -> np.ndarray:
    """out[c] = a[c + offset], False where c + offset is outside."""
    out = np.zeros_like(a)
    src, dst = [], []
    for o, n in zip(offset, a.shape):
        src.append(slice(max(o, 0), n + min(o, 0)))
        dst.append(slice(max(-o, 0), n + min(-o, 0)))
    out[tuple(dst)] = a[tuple(src)]
    return out


def allowed_moves(free: np.ndarray) -> np.ndarray:
    """(26, nx, ny, nz) bool: the move OFFSETS[d] from each voxel is allowed (no corner cutting).

    The voxels a move's bounding box adds to its start are the moves along every non-empty subset of
    its axes, themselves among the 26 offsets: each shifted grid is computed once and shared."""
    index = {tuple(o): d for d, o in enumerate(OFFSETS.tolist())}
    shifted = [_shift(free, o) for o in OFFSETS]
    allowed = np.empty((len(OFFSETS),) + free.shape, dtype=bool)
    for d, offset in enumerate(OFFSETS.tolist()):
        ok = free & shifted[d]
        nonzero = [a for a in range(3) if offset[a] != 0]
        for r in range(1, len(nonzero)):
            for axes in itertools.combinations(nonzero, r):
                ok &= shifted[index[tuple(offset[a] if a in axes else 0 for a in range(3))]]
        allowed[d] = ok
    return allowed


def connected_component(free: np.ndarray, seed) -> np.ndarray:
    """Voxels reachable from ``seed`` through face-adjacent free voxels.

    With the no-corner-cutting rule, 26-neighbourhood reachability equals face (6-) connectivity.
    """
    reach = np.zeros_like(free)
    if not free[tuple(seed)]:
        return reach
    reach[tuple(seed)] = True
    count = 1
    while True:
        grown = reach.copy()
        grown[1:] |= reach[:-1]
        grown[:-1] |= reach[1:]
        grown[:, 1:] |= reach[:, :-1]
        grown[:, :-1] |= reach[:, 1:]
        grown[:, :, 1:] |= reach[:, :, :-1]
        grown[:, :, :-1] |= reach[:, :, 1:]
        grown &= free
        new_count = int(np.count_nonzero(grown))
        if new_count == count:
            return reach
        reach, count = grown, new_count


def largest_component(free: np.ndarray, compiled: bool = True) -> np.ndarray:
    """The largest face-connected region of free voxels (the first in C order among equally large ones);
    ``compiled=False`` runs the Python reference."""
    fast = kernels() if compiled else None
    if fast is not None:
        return fast.largest_region(np.ascontiguousarray(free, dtype=bool))
    remaining = free.copy()
    best = np.zeros_like(free)
    while remaining.sum() > best.sum():
        seed = np.argwhere(remaining)[0]
        comp = connected_component(remaining, seed)
        if comp.sum() > best.sum():
            best = comp
        remaining &= ~comp
    return best


def erode(free: np.ndarray, cells: int) -> np.ndarray:
    """Free voxels whose (2*cells+1)^3 neighbourhood is free (outside the grid counts as occupied).

    A box minimum filter is separable: it is applied one axis at a time."""
    out = np.array(free, dtype=bool)
    for _ in range(cells):
        for axis in range(3):
            a = np.moveaxis(out, axis, 0)
            b = a.copy()
            b[:-1] &= a[1:]
            b[1:] &= a[:-1]
            b[0] = b[-1] = False
            out = np.moveaxis(b, 0, axis)
    return out


class GridPlanner:
    """A* on one occupancy grid; construct once per layout, query many start/goal pairs.

    ``compiled=False`` runs the Python reference search instead of the compiled kernel."""

    def __init__(self, occupied: np.ndarray, compiled: bool = True):
        self.free = np.ascontiguousarray(~np.asarray(occupied, dtype=bool))
        self.shape = self.free.shape
        self.compiled = compiled and kernels() is not None
        """Whether the compiled kernels search (numba installed and ``compiled``)."""
        strides = np.array([self.shape[1] * self.shape[2], self.shape[2], 1])
        self._flat_offsets = (OFFSETS @ strides).tolist()
        self._strides = strides

    @functools.cached_property
    def _allowed(self) -> np.ndarray:
        """(ncell, 26) allowed moves, for the Python search only."""
        return allowed_moves(self.free).reshape(len(OFFSETS), -1).T.copy()

    def plan(self, start, goal) -> list[tuple[int, int, int]] | None:
        """Optimal voxel path from ``start`` to ``goal`` (both included), or None if there is none."""
        start, goal = tuple(int(v) for v in start), tuple(int(v) for v in goal)
        if not (self._inside(start) and self._inside(goal)) or not (self.free[start] and self.free[goal]):
            return None
        fast = kernels() if self.compiled else None
        if fast is not None:
            path = fast.astar(self.free, OFFSETS, COSTS, np.array(start), np.array(goal))
            return [(int(i), int(j), int(k)) for i, j, k in path.tolist()] if len(path) else None
        s, g = self._flat(start), self._flat(goal)
        ny, nz = self.shape[1], self.shape[2]
        gi, gj, gk = goal

        def h(idx: int) -> float:
            i, rem = divmod(idx, ny * nz)
            j, k = divmod(rem, nz)
            a, b, c = sorted((abs(i - gi), abs(j - gj), abs(k - gk)))
            return (_SQ3 - _SQ2) * a + (_SQ2 - 1.0) * b + c

        g_cost = {s: 0.0}
        parent = {s: -1}
        heap = [(h(s), 0.0, s)]
        closed = set()
        allowed, offsets, costs = self._allowed, self._flat_offsets, COSTS.tolist()
        while heap:
            _, neg_g, cur = heapq.heappop(heap)
            if cur in closed:
                continue
            if cur == g:
                return self._unwind(parent, g)
            closed.add(cur)
            base = g_cost[cur]
            row = allowed[cur]
            for d in np.flatnonzero(row).tolist():
                nxt = cur + offsets[d]
                new = base + costs[d]
                if new < g_cost.get(nxt, math.inf) - 1e-12:
                    g_cost[nxt] = new
                    parent[nxt] = cur
                    heapq.heappush(heap, (new + h(nxt), -new, nxt))
        return None

    @staticmethod
    def path_length(path) -> float:
        """Length of a voxel path in voxels."""
        steps = np.abs(np.diff(np.asarray(path), axis=0)).sum(axis=1)
        return float(np.sqrt(steps).sum())

    def _inside(self, idx) -> bool:
        return all(0 <= v < n for v, n in zip(idx, self.shape))

    def _flat(self, idx) -> int:
        return int(np.dot(idx, self._strides))

    def _unwind(self, parent: dict, goal: int) -> list[tuple[int, int, int]]:
        out = []
        cur = goal
        while cur != -1:
            i, j, k = (int(v) for v in np.unravel_index(cur, self.shape))
            out.append((i, j, k))
            cur = parent[cur]
        return out[::-1]
