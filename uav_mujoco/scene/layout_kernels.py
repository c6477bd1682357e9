"""The layout generator of ``layout`` as one compiled kernel (numba), for fast resets.

It draws from the caller's ``numpy.random.Generator`` (numba's Generator draws what NumPy's draws, from
the same state) in the order the Python generator does and performs the same float operations, so a
seed gives the same layout either way (``tests/lattice/test_kernels.py`` compares them). Parts come back as rows
``[kind, x, y, z, size0, size1, size2, yaw]``; ``layout`` names them.
"""

from __future__ import annotations

import numba
import numpy as np

from uav_mujoco.scene.kernels import first_fit

TUNNEL, WALL, FLOATING, PILLAR = 0, 1, 2, 3
"""Element kinds in the order they are placed (largest first)."""


@numba.njit(cache=True)
def _element(kind, rng, ranges, height, thickness, tunnel_inner):
    """Parts (k, 8) of one element around x = y = 0, drawn as ``generate_layout``'s ``make`` functions do.

    ``ranges`` rows: wall length, wall height, pillar radius, floating size, tunnel length."""
    if kind == WALL:
        length = rng.uniform(ranges[0, 0], ranges[0, 1])
        wall_height = min(rng.uniform(ranges[1, 0], ranges[1, 1]), height)
        along_x = rng.integers(0, 2) != 0
        parts = np.zeros((1, 8))
        parts[0, 0] = WALL
        parts[0, 3] = wall_height / 2
        parts[0, 4:6] = (length / 2, thickness / 2) if along_x else (thickness / 2, length / 2)
        parts[0, 6] = wall_height / 2
        return parts
    if kind == PILLAR:
        r = rng.uniform(ranges[2, 0], ranges[2, 1])
        parts = np.zeros((1, 8))
        parts[0, 0] = PILLAR
        parts[0, 3] = height / 2
        parts[0, 4], parts[0, 5] = r, height / 2
        return parts
    if kind == FLOATING:
        a = rng.uniform(ranges[3, 0], ranges[3, 1])
        b = rng.uniform(ranges[3, 0], ranges[3, 1])
        c = rng.uniform(ranges[3, 0], ranges[3, 1])
        z = rng.uniform(1.0 + c / 2, height - 1.0 - c / 2)
        parts = np.zeros((1, 8))
        parts[0, 0] = FLOATING
        parts[0, 3] = z
        parts[0, 4], parts[0, 5], parts[0, 6] = a / 2, b / 2, c / 2
        parts[0, 7] = rng.uniform(0, np.pi)
        return parts
    length = rng.uniform(ranges[4, 0], ranges[4, 1])
    width, inner_h = tunnel_inner[0], tunnel_inner[1]
    t = 0.2
    along_x = rng.integers(0, 2) != 0
    side = width / 2 + t / 2
    parts = np.zeros((3, 8))
    parts[:, 0] = TUNNEL
    for n in range(2):
        offset = side if n == 0 else -side
        if along_x:
            parts[n, 1:4] = (0.0, 0.0 + offset, inner_h / 2)
            parts[n, 4:7] = (length / 2, t / 2, inner_h / 2)
        else:
            parts[n, 1:4] = (0.0 + offset, 0.0, inner_h / 2)
            parts[n, 4:7] = (t / 2, length / 2, inner_h / 2)
    parts[2, 3] = inner_h + t / 2
    if along_x:
        parts[2, 4:7] = (length / 2, width / 2 + t, t / 2)
    else:
        parts[2, 4:7] = (width / 2 + t, length / 2, t / 2)
    return parts


@numba.njit(cache=True)
def _bounds(parts):
    """``layout._bounds`` of each part: (lo, hi), each (k, 3)."""
    k = parts.shape[0]
    lo, hi = np.empty((k, 3)), np.empty((k, 3))
    for p in range(k):
        if parts[p, 0] == PILLAR:
            h0, h1, h2 = parts[p, 4], parts[p, 4], parts[p, 5]
        else:
            c, s = abs(np.cos(parts[p, 7])), abs(np.sin(parts[p, 7]))
            h0 = c * parts[p, 4] + s * parts[p, 5]
            h1 = s * parts[p, 4] + c * parts[p, 5]
            h2 = parts[p, 6]
        lo[p, 0], lo[p, 1], lo[p, 2] = parts[p, 1] - h0, parts[p, 2] - h1, parts[p, 3] - h2
        hi[p, 0], hi[p, 1], hi[p, 2] = parts[p, 1] + h0, parts[p, 2] + h1, parts[p, 3] + h2
    return lo, hi


@numba.njit(cache=True)
def generate(rng, counts, ranges, height, thickness, tunnel_inner, area_lo, area_hi, gap, rounds, candidates):
    """All parts (n, 8) of one layout with ``counts[kind]`` elements of each kind; (parts, failed kind,
    failed index), the kind -1 when every element was placed."""
    total = counts[TUNNEL] * 3 + counts[WALL] + counts[FLOATING] + counts[PILLAR]
    out = np.zeros((total, 8))
    placed_lo, placed_hi = np.zeros((total, 3)), np.zeros((total, 3))
    n = 0
    for kind in range(4):
        for index in range(counts[kind]):
            done = False
            for _ in range(rounds):
                parts = _element(kind, rng, ranges, height, thickness, tunnel_inner)
                rel_lo, rel_hi = _bounds(parts)
                k = parts.shape[0]
                centres = np.zeros((candidates, 2))
                for c in range(candidates):
                    for a in range(2):
                        centres[c, a] = rng.uniform(area_lo[a], area_hi[a])
                lo, hi = np.empty((candidates, k, 3)), np.empty((candidates, k, 3))
                for c in range(candidates):
                    for p in range(k):
                        lo[c, p, 0], hi[c, p, 0] = rel_lo[p, 0] + centres[c, 0], rel_hi[p, 0] + centres[c, 0]
                        lo[c, p, 1], hi[c, p, 1] = rel_lo[p, 1] + centres[c, 1], rel_hi[p, 1] + centres[c, 1]
                        lo[c, p, 2], hi[c, p, 2] = rel_lo[p, 2] + 0.0, rel_hi[p, 2] + 0.0
                chosen = first_fit(lo, hi, placed_lo[:n], placed_hi[:n], area_lo, area_hi, gap)
                if chosen >= 0:
                    for p in range(k):
                        out[n] = parts[p]
                        out[n, 1] = parts[p, 1] + centres[chosen, 0]
                        out[n, 2] = parts[p, 2] + centres[chosen, 1]
                        placed_lo[n], placed_hi[n] = lo[chosen, p], hi[chosen, p]
                        n += 1
                    done = True
                    break
            if not done:
                return out[:n], kind, index
    return out, -1, -1
