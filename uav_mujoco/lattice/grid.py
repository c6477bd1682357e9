"""A world-aligned voxel lattice: index <-> position conversions shared by scene, sensor and planner."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class VoxelGrid:
    """Voxel (i, j, k) covers origin + voxel * [i, i+1) x [j, j+1) x [k, k+1)."""

    origin: tuple[float, float, float]
    shape: tuple[int, int, int]
    voxel: float

    @classmethod
    def covering(cls, lo, hi, voxel: float) -> "VoxelGrid":
        lo = np.asarray(lo, dtype=float)
        shape = np.ceil((np.asarray(hi, dtype=float) - lo) / voxel - 1e-9).astype(int)
        (x, y, z), (nx, ny, nz) = (float(v) for v in lo), (int(v) for v in shape)
        return cls((x, y, z), (nx, ny, nz), float(voxel))

    @property
    def lo(self) -> np.ndarray:
        return np.asarray(self.origin)

    @property
    def hi(self) -> np.ndarray:
        return self.lo + self.voxel * np.asarray(self.shape)

    def index_of(self, pos) -> np.ndarray:
        """Index of the voxel containing each position (not clipped to the grid)."""
        return np.floor((np.asarray(pos, dtype=float) - self.lo) / self.voxel).astype(int)

    def centre_of(self, index) -> np.ndarray:
        return self.lo + (np.asarray(index, dtype=float) + 0.5) * self.voxel

    def contains_index(self, index) -> np.ndarray:
        index = np.asarray(index)
        return np.all((index >= 0) & (index < np.asarray(self.shape)), axis=-1)
