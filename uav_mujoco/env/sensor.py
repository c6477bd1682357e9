"""The UAV's local voxel map: a (C, n, n, n) uint8 window of the occupancy lattice centred on the UAV.

The window is world-aligned (axes x, y, z of the world, index order [x][y][z]) and its centre voxel
is the lattice voxel that contains the UAV, as in the paper's grid world where the robot occupies one
cell. Static occupancy comes from the scene's ray-cast grid; moving drones are ray cast into the window
at every step (see ``occupancy`` for which voxels count as occupied). Voxels outside the arena count as
occupied, since the arena is closed.

Channels (``MapConfig.channels``, any order, each at most once):
- ``occupancy``: 1 where a static obstacle or a mover occupies the voxel (the paper's O_local);
- ``movers``: movers only, so a policy can tell what moves;
- ``previous``: the ``occupancy`` channel of the previous step as it was (zeros after reset), in the
  previous step's window: where the UAV moved, every static voxel in it is one voxel off;
- ``movers_previous``: the movers' voxels of the previous step in this step's window (world-aligned,
  zeros after reset and where the previous window did not reach): beside ``occupancy`` it shows each
  mover now and a step before, and nothing static differs, so a mover's motion is one subtraction away;
- ``occluded``: 1 where the voxel is hidden from the UAV by an occupied voxel (needs ``visibility``);
- ``visited``: 1 where the UAV's voxel has been since the reset (its own voxel included): a memory of
  the episode, so that a policy can tell a loop from progress (not in the paper);
- ``revisited``: 1 where the UAV has entered the voxel at least twice since the reset (the reset's voxel
  counts as one entry, staying put is no new one): in a loop between voxels the third visit then looks
  different from the second, which ``visited`` alone cannot show (not in the paper).
With ``visibility=True`` the ``occupancy`` and ``movers`` channels keep only voxels the UAV can see: a
voxel is seen when no occupied voxel lies on the straight segment from the centre voxel to it (sampled
every quarter voxel); occluded voxels read 0 there and 1 in ``occluded``.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import mujoco
import numpy as np

from uav_mujoco.env.shield import box_distances
from uav_mujoco.errors import check_int_range, fail
from uav_mujoco.lattice.compiled import kernels
from uav_mujoco.lattice.grid import VoxelGrid
from uav_mujoco.lattice.occupancy import sphere_voxels, voxelise

MAP_CHANNELS = ("occupancy", "movers", "previous", "movers_previous", "occluded", "visited", "revisited")


@dataclass(frozen=True)
class MapConfig:
    """The local voxel map."""

    size: int = 15
    """Voxels per side of the cubic window (odd, so that the UAV's voxel is its centre)."""
    channels: tuple[str, ...] = ("occupancy",)
    """Channels of the map, see the module docstring."""
    visibility: bool = False
    """Keep only what the UAV can see; occluded voxels go to the 'occluded' channel."""
    lines_per_voxel: int = 2
    """Sample lines per voxel side used when ray casting movers into the map."""

    def __post_init__(self) -> None:
        check_int_range("MapConfig", "size", self.size, 3, 63)
        if self.size % 2 == 0:
            fail("MapConfig", "size", self.size, "must be odd so that the UAV's voxel is the centre")
        if not isinstance(self.channels, tuple) or not self.channels:
            fail("MapConfig", "channels", self.channels, f"must be a non-empty tuple of {MAP_CHANNELS}")
        for channel in self.channels:
            if channel not in MAP_CHANNELS:
                fail("MapConfig", "channels", self.channels, f"each entry must be one of {MAP_CHANNELS}")
        if len(set(self.channels)) != len(self.channels):
            fail("MapConfig", "channels", self.channels, "must not repeat a channel")
        if "occluded" in self.channels and not self.visibility:
            fail("MapConfig", "channels", self.channels, "'occluded' needs visibility=True")
        check_int_range("MapConfig", "lines_per_voxel", self.lines_per_voxel, 1, 8)


class VoxelSensor:
    """Builds local maps from a static occupancy grid plus the dynamic geoms ray cast at each call."""

    def __init__(
        self,
        model: mujoco.MjModel,
        grid: VoxelGrid,
        static_occupied: np.ndarray,
        dynamic_geoms,
        uav_body: int,
        config: MapConfig = MapConfig(),
    ):
        self.model = model
        self.grid = grid
        self.config = config
        self.uav_body = int(uav_body)
        self.dynamic_geoms = np.asarray(dynamic_geoms, dtype=int)
        self._half = config.size // 2
        self._padded = np.pad(np.asarray(static_occupied, dtype=np.uint8), self._half, constant_values=1)
        self._rbound = model.geom_rbound[self.dynamic_geoms].copy()
        sizes = model.geom_size[self.dynamic_geoms, 0]
        # spheres no larger than a voxel (the scene's movers, other UAVs) take the fast path, one call per radius
        spheres = bool(len(sizes)) and bool(
            np.all(model.geom_type[self.dynamic_geoms] == mujoco.mjtGeom.mjGEOM_SPHERE) and np.all(sizes <= grid.voxel)
        )
        self._sphere_groups: list[tuple[np.ndarray, float]] | None = (
            [(sizes == r, float(r)) for r in np.unique(sizes)] if spheres else None
        )
        self._previous = np.zeros((config.size,) * 3, dtype=np.uint8)
        self._previous_movers: tuple[np.ndarray, np.ndarray] | None = None
        """(window origin, movers' layer) of the previous observation."""
        memory = {"visited", "revisited"} & set(config.channels)
        self._visits: np.ndarray | None = np.zeros_like(self._padded) if memory else None
        """Entries into each voxel since the reset (saturating at 255), on the padded lattice."""
        self._last_cell: tuple[int, ...] | None = None
        self._paths = _sight_lines(config.size) if config.visibility else None

    def set_static(self, static_occupied: np.ndarray) -> None:
        """Take a new static occupancy grid of the same shape (a new layout in the same model)."""
        h = self._half
        self._padded[h:-h, h:-h, h:-h] = static_occupied

    def reset(self) -> None:
        self._previous[:] = 0
        self._previous_movers = None
        if self._visits is not None:
            self._visits[:] = 0
        self._last_cell = None

    def centre_index(self, pos) -> np.ndarray:
        """Lattice index of the map's centre voxel for a UAV at ``pos`` (the voxel it is in, kept in the grid)."""
        return np.clip(self.grid.index_of(pos), 0, np.asarray(self.grid.shape) - 1)

    def window_origin_index(self, pos) -> np.ndarray:
        """Lattice index of the window's first voxel for a UAV at ``pos``."""
        return self.centre_index(pos) - self._half

    def window(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """The window at the UAV's position, without touching the sensor's state: its first lattice
        index, its occupancy (static and movers) and the movers' layer (None without movers)."""
        n = self.config.size
        first = self.window_origin_index(data.xpos[self.uav_body])
        i, j, k = first + self._half  # the window's first voxel in the padded grid
        static = self._padded[i : i + n, j : j + n, k : k + n]
        movers = self.movers_in_window(data, first)
        occupancy = static | movers if movers is not None else static.copy()
        return first, occupancy, movers

    def occluded(self, occupancy: np.ndarray) -> np.ndarray | None:
        """1 where a voxel is hidden from the centre by an occupied voxel (None without visibility)."""
        if self._paths is None:
            return None
        flat = np.append(occupancy.ravel(), 0)
        return flat[self._paths].any(axis=1).reshape(occupancy.shape).astype(np.uint8)

    def observe(self, data: mujoco.MjData) -> np.ndarray:
        """A fresh (C, n, n, n) uint8 map for the UAV's current position."""
        n = self.config.size
        first, occupancy, movers = self.window(data)
        occluded = self.occluded(occupancy)
        if occluded is not None:
            visible = 1 - occluded
            occupancy = occupancy * visible
            movers = movers * visible if movers is not None else None
        if self._visits is not None:
            cell = tuple(int(v) for v in first + 2 * self._half)  # the UAV's voxel in the padded lattice
            if cell != self._last_cell:
                self._visits[cell] = min(int(self._visits[cell]) + 1, 255)
                self._last_cell = cell
        out = np.empty((len(self.config.channels), n, n, n), dtype=np.uint8)
        for c, name in enumerate(self.config.channels):
            if name == "occupancy":
                out[c] = occupancy
            elif name == "movers":
                out[c] = movers if movers is not None else 0
            elif name == "previous":
                out[c] = self._previous
            elif name == "movers_previous":
                out[c] = self._movers_before(first)
            elif name in ("visited", "revisited"):
                visits = self._visits
                assert visits is not None  # allocated when either channel is configured
                i, j, k = first + self._half
                out[c] = visits[i : i + n, j : j + n, k : k + n] >= (1 if name == "visited" else 2)
            else:
                assert occluded is not None  # the channel implies visibility (MapConfig checks it)
                out[c] = occluded
        self._previous = occupancy
        if movers is not None:
            self._previous_movers = (first, movers)
        return out

    def _movers_before(self, first: np.ndarray) -> np.ndarray:
        """The previous observation's movers' layer moved into the window starting at ``first``."""
        n = self.config.size
        out = np.zeros((n,) * 3, dtype=np.uint8)
        if self._previous_movers is None:
            return out
        before, layer = self._previous_movers
        shift = before - first  # the old window's voxel a is the new window's a + shift
        if np.any(np.abs(shift) >= n):
            return out
        src = tuple(slice(max(0, -int(d)), n - max(0, int(d))) for d in shift)
        dst = tuple(slice(max(0, int(d)), n - max(0, -int(d))) for d in shift)
        out[dst] = layer[src]
        return out

    def static_distance(self, position) -> float:
        """Distance in m from ``position`` to the nearest statically occupied voxel (its box) among the 27
        around the voxel it is in, outside the arena counting occupied as in the map; inf when all are free,
        0 inside one. The clearance reward term's input."""
        centre = self.centre_index(position)
        c = centre + self._half  # the voxel in the padded lattice
        block = self._padded[c[0] - 1 : c[0] + 2, c[1] - 1 : c[1] + 2, c[2] - 1 : c[2] + 2].astype(bool)
        offset = np.asarray(position, dtype=np.float64) - self.grid.centre_of(centre)
        return float(box_distances(offset, block, self.grid.voxel))

    def dynamic_neighbours(self, data: mujoco.MjData) -> int:
        """How many of the 26 voxels around the UAV's voxel the dynamic geoms (movers, other UAVs) occupy
        now; the sensor's state is left untouched."""
        first = self.window_origin_index(data.xpos[self.uav_body])
        movers = self.movers_in_window(data, first)
        if movers is None:
            return 0
        c = self._half
        return int(movers[c - 1 : c + 2, c - 1 : c + 2, c - 1 : c + 2].sum() - movers[c, c, c])

    def movers_in_window(self, data: mujoco.MjData, first: np.ndarray) -> np.ndarray | None:
        """The movers' voxels in the window starting at lattice index ``first`` (None without movers)."""
        if not len(self.dynamic_geoms):
            return None
        lo = self.grid.lo + first * self.grid.voxel
        hi = lo + self.config.size * self.grid.voxel
        pos = data.geom_xpos[self.dynamic_geoms]
        near = np.all((pos + self._rbound[:, None] > lo) & (pos - self._rbound[:, None] < hi), axis=1)
        layer = np.zeros((self.config.size,) * 3, dtype=np.uint8)
        if not near.any():
            return layer
        groups = self._sphere_groups
        fast = kernels() if groups is not None else None
        if fast is not None:
            for member, radius in groups:  # type: ignore[union-attr]
                if (near & member).any():
                    fast.sphere_layer(
                        layer,
                        pos[near & member],
                        radius,
                        self.grid.lo,
                        self.grid.voxel,
                        self.config.lines_per_voxel,
                        first,
                    )
            return layer
        if groups is not None:
            lines = self.config.lines_per_voxel
            cells = (
                np.concatenate(
                    [
                        sphere_voxels(pos[near & m], r, self.grid, lines).reshape(-1, 3)
                        for m, r in groups
                        if (near & m).any()
                    ]
                )
                - first
            )
        else:
            cells = (
                voxelise(
                    self.model, data, self.dynamic_geoms[near], self.grid, self.config.lines_per_voxel, bounds=(lo, hi)
                )
                - first
            )
        inside = np.all((cells >= 0) & (cells < self.config.size), axis=1)
        cells = cells[inside]
        layer[cells[:, 0], cells[:, 1], cells[:, 2]] = 1
        return layer


@functools.lru_cache(maxsize=4)
def _sight_lines(n: int) -> np.ndarray:
    """(n^3, L) flat indices of the voxels between the centre and each voxel; n^3 pads short rows."""
    half = n // 2
    idx = np.stack(np.meshgrid(*(np.arange(n),) * 3, indexing="ij"), axis=-1).reshape(-1, 3)
    rows = []
    for target in idx:
        delta = target - half
        steps = max(int(np.abs(delta).max()) * 4, 1)
        t = (np.arange(1, steps) / steps)[:, None]
        cells = np.unique(np.floor(half + 0.5 + t * delta).astype(int), axis=0)
        keep = ~(np.all(cells == half, axis=1) | np.all(cells == target, axis=1))
        rows.append(np.ravel_multi_index(cells[keep].T, (n, n, n)) if keep.any() else np.zeros(0, dtype=int))
    width = max(len(r) for r in rows)
    paths = np.full((len(rows), max(width, 1)), n**3, dtype=np.int64)
    for r, row in enumerate(rows):
        paths[r, : len(row)] = row
    return paths
