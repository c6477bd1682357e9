"""Free boxes of voxels: summed-volume tables and the eight-lookup test that a box holds no obstacle.

Pure Python on numpy arrays, so that the numba kernels (``lattice.kernels``) compile the very same function
the Python path runs."""

from __future__ import annotations

import numpy as np


def summed_volume(region: np.ndarray) -> np.ndarray:
    """Zero-padded 3D prefix sums: the free-voxel count of any box in eight lookups."""
    table = np.zeros(tuple(n + 1 for n in region.shape), dtype=np.int64)
    table[1:, 1:, 1:] = region.cumsum(0).cumsum(1).cumsum(2)
    return table


def box_is_free(table, lo, hi) -> bool:
    """Every voxel of the inclusive index box [lo, hi] is free, by ``table`` (``summed_volume``)."""
    a, b, c = lo[0], lo[1], lo[2]
    d, e, f = hi[0] + 1, hi[1] + 1, hi[2] + 1
    total = (
        table[d, e, f]
        - table[a, e, f]
        - table[d, b, f]
        - table[d, e, c]
        + table[a, b, f]
        + table[a, e, c]
        + table[d, b, c]
        - table[a, b, c]
    )
    return total == (d - a) * (e - b) * (f - c)
