import heapq
import itertools
import math

import numpy as np

from uav_mujoco.lattice.planning import OFFSETS, GridPlanner, connected_component, erode, largest_component, octile


def _dijkstra(free: np.ndarray, start, goal) -> float:
    """Slow reference: Dijkstra over the same move rule (all voxels of a move's bounding box free)."""
    dist = {tuple(start): 0.0}
    heap = [(0.0, tuple(start))]
    while heap:
        d, cur = heapq.heappop(heap)
        if cur == tuple(goal):
            return d
        if d > dist.get(cur, math.inf):
            continue
        for o in OFFSETS:
            nxt = tuple(np.add(cur, o))
            box = [tuple(np.add(cur, np.where(mask, o, 0))) for mask in itertools.product((0, 1), repeat=3)]
            if not all(all(0 <= c < n for c, n in zip(b, free.shape)) and free[b] for b in box):
                continue
            nd = d + math.sqrt(np.abs(o).sum())
            if nd < dist.get(nxt, math.inf) - 1e-12:
                dist[nxt] = nd
                heapq.heappush(heap, (nd, nxt))
    return math.inf


def test_astar_is_optimal_against_dijkstra(rng):
    for _ in range(25):
        occupied = rng.random((8, 8, 5)) < 0.25
        free_cells = np.argwhere(~occupied)
        s, g = free_cells[rng.choice(len(free_cells), 2, replace=False)]
        path = GridPlanner(occupied).plan(s, g)
        ref = _dijkstra(~occupied, s, g)
        if path is None:
            assert ref == math.inf
        else:
            assert abs(GridPlanner.path_length(path) - ref) < 1e-9
            assert tuple(path[0]) == tuple(s) and tuple(path[-1]) == tuple(g)


def test_paths_never_cut_corners():
    occupied = np.zeros((3, 3, 1), dtype=bool)
    occupied[1, 0, 0] = occupied[0, 1, 0] = True
    assert GridPlanner(occupied).plan((0, 0, 0), (1, 1, 0)) is None
    occupied[0, 1, 0] = False
    path = GridPlanner(occupied).plan((0, 0, 0), (1, 1, 0))
    assert path == [(0, 0, 0), (0, 1, 0), (1, 1, 0)]


def test_open_space_length_is_octile():
    planner = GridPlanner(np.zeros((10, 10, 10), dtype=bool))
    for goal in [(9, 0, 0), (5, 5, 0), (3, 6, 9)]:
        path = planner.plan((0, 0, 0), goal)
        assert abs(GridPlanner.path_length(path) - octile((0, 0, 0), goal)) < 1e-9


def test_connectivity_and_erosion():
    free = np.ones((6, 6, 3), dtype=bool)
    free[3, :, :] = False
    comp = connected_component(free, (0, 0, 0))
    assert comp.sum() == 3 * 6 * 3 and not comp[4:].any()
    assert largest_component(free).sum() == 3 * 6 * 3
    eroded = erode(np.ones((5, 5, 5), dtype=bool), 1)
    assert eroded.sum() == 27 and eroded[2, 2, 2]


def test_separable_erosion_equals_the_26_neighbour_definition(rng):
    free = rng.random((12, 10, 6)) > 0.1
    for cells in (1, 2):
        expected = free.copy()
        for _ in range(cells):
            padded = np.pad(expected, 1)
            step = expected.copy()
            for o in OFFSETS:
                step &= padded[1 + o[0] : 13 + o[0], 1 + o[1] : 11 + o[1], 1 + o[2] : 7 + o[2]]
            expected = step
        assert (erode(free, cells) == expected).all()
