"""Random obstacle layouts as plain geometry (no MuJoCo): walls, pillars, floating boxes and tunnels.

Placement is rejection sampling on bounding boxes: every obstacle keeps a clearance from the arena's
boundary and from the others, so routes exist between them; the scene builder then checks on the
voxel grid that the free volume is connected.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from uav_mujoco.errors import LayoutError
from uav_mujoco.lattice.compiled import kernels
from uav_mujoco.scene.config import SceneConfig

BOUNDARY_MARGIN = 0.6
"""Free gap in m kept between any obstacle and the arena's boundary walls."""
GAP = 0.8
"""Free gap in m kept between the bounds of two obstacles (a UAV fits through with margin)."""
TRIES = 480


@dataclass(frozen=True)
class Primitive:
    """One static geom: ``size`` holds MuJoCo half-sizes (box) or (radius, half-height) (cylinder)."""

    name: str
    kind: str
    shape: str
    pos: tuple[float, float, float]
    size: tuple[float, float, float]
    yaw: float = 0.0


def _bounds(p: Primitive) -> tuple[list, list]:
    """World axis-aligned bounds (lo, hi) of a primitive, as lists."""
    x, y, z = p.pos
    if p.shape == "cylinder":
        half = (p.size[0], p.size[0], p.size[1])
    else:
        c, s = abs(np.cos(p.yaw)), abs(np.sin(p.yaw))
        half = (c * p.size[0] + s * p.size[1], s * p.size[0] + c * p.size[1], p.size[2])
    return [x - half[0], y - half[1], z - half[2]], [x + half[0], y + half[1], z + half[2]]


class _Placer:
    """Places groups of parts (built around x = y = 0) at random centres, CANDIDATES at a time."""

    CANDIDATES = 48

    def __init__(self, config: SceneConfig, rng: np.random.Generator):
        self.config = config
        self.rng = rng
        sx, sy, _ = config.arena_size
        self.lo = np.array([-sx / 2 + BOUNDARY_MARGIN, -sy / 2 + BOUNDARY_MARGIN])
        self.hi = -self.lo
        self.placed: list[Primitive] = []
        self._lo = np.zeros((0, 3))
        self._hi = np.zeros((0, 3))

    def _first_fit(self, lo: np.ndarray, hi: np.ndarray, compiled: bool = True) -> int | None:
        """Index of the first candidate whose parts (candidates, parts, 3) are inside and clear of the rest
        (``scene.kernels.first_fit`` where numba is installed, the same comparisons)."""
        fast = kernels() if compiled else None
        if fast is not None:
            chosen = fast.first_fit(lo, hi, self._lo, self._hi, self.lo, self.hi, GAP)
            return None if chosen < 0 else int(chosen)
        inside = np.all(lo[..., :2] >= self.lo, axis=(1, 2)) & np.all(hi[..., :2] <= self.hi, axis=(1, 2))
        if len(self._lo):
            clash = (lo[:, :, None, :] < self._hi + GAP) & (self._lo < hi[:, :, None, :] + GAP)
            inside &= ~np.any(clash.all(axis=3), axis=(1, 2))
        hits = np.flatnonzero(inside)
        return int(hits[0]) if len(hits) else None

    def place(self, field: str, index: int, make) -> None:
        for _ in range(TRIES // self.CANDIDATES + 1):
            parts = make(index)
            bounds = [_bounds(p) for p in parts]
            rel_lo, rel_hi = np.array([b[0] for b in bounds]), np.array([b[1] for b in bounds])
            centres = np.zeros((self.CANDIDATES, 1, 3))
            centres[:, 0, :2] = self.rng.uniform(self.lo, self.hi, size=(self.CANDIDATES, 2))
            lo, hi = rel_lo + centres, rel_hi + centres
            chosen = self._first_fit(lo, hi)
            if chosen is not None:
                dx, dy = centres[chosen, 0, :2].tolist()
                self.placed.extend(
                    Primitive(p.name, p.kind, p.shape, (p.pos[0] + dx, p.pos[1] + dy, p.pos[2]), p.size, p.yaw)
                    for p in parts
                )
                self._lo = np.concatenate([self._lo, lo[chosen]])
                self._hi = np.concatenate([self._hi, hi[chosen]])
                return
        self.fail(field, index)

    def fail(self, field: str, index: int) -> None:
        raise LayoutError(
            f"could not place element {index + 1} of SceneConfig.{field}="
            f"{self.config.active_count(field)} after {TRIES} tries: lower {field} or the obstacle sizes"
        )

    def uniform(self, pair) -> float:
        return float(self.rng.uniform(*pair))


_FIELDS = ("n_tunnels", "n_walls", "n_floating", "n_pillars")
"""Element counts in placing order (largest first: tunnels and walls are the hardest to fit)."""
_KINDS = ("tunnel", "wall", "floating", "pillar")
_TUNNEL_PARTS = ("left", "right", "roof")


def generate_layout(config: SceneConfig, rng: np.random.Generator, compiled: bool = True) -> list[Primitive]:
    """Static obstacles of one random layout of ``config``'s kind, named ``{kind}_{i}``.

    Runs as ``layout_kernels.generate`` where numba is installed (the same draws and operations, the
    same layout); ``compiled=False`` runs the Python reference below."""
    fast = kernels("layout_kernels") if compiled else None
    if fast is not None:
        return _compiled_layout(fast, config, rng)
    placer = _Placer(config, rng)
    height = config.arena_size[2]

    def wall(i: int) -> list[Primitive]:
        length = placer.uniform(config.wall_length_range)
        wall_height = min(placer.uniform(config.wall_height_range), height)
        along_x = bool(rng.integers(2))
        x, y = 0.0, 0.0
        half = (length / 2, config.wall_thickness / 2) if along_x else (config.wall_thickness / 2, length / 2)
        return [Primitive(f"wall_{i}", "wall", "box", (x, y, wall_height / 2), (*half, wall_height / 2))]

    def pillar(i: int) -> list[Primitive]:
        r = placer.uniform(config.pillar_radius_range)
        x, y = 0.0, 0.0
        return [Primitive(f"pillar_{i}", "pillar", "cylinder", (x, y, height / 2), (r, height / 2, 0.0))]

    def floating(i: int) -> list[Primitive]:
        a, b, c = (placer.uniform(config.floating_size_range) for _ in range(3))
        x, y = 0.0, 0.0
        z = float(rng.uniform(1.0 + c / 2, height - 1.0 - c / 2))
        return [
            Primitive(
                f"floating_{i}", "floating", "box", (x, y, z), (a / 2, b / 2, c / 2), float(rng.uniform(0, np.pi))
            )
        ]

    def tunnel(i: int) -> list[Primitive]:
        length = placer.uniform(config.tunnel_length_range)
        width, inner_h = config.tunnel_inner
        t = 0.2
        along_x = bool(rng.integers(2))
        x, y = 0.0, 0.0
        side = width / 2 + t / 2
        parts = []
        for name, offset in (("left", side), ("right", -side)):
            pos = (x, y + offset, inner_h / 2) if along_x else (x + offset, y, inner_h / 2)
            half = (length / 2, t / 2, inner_h / 2) if along_x else (t / 2, length / 2, inner_h / 2)
            parts.append(Primitive(f"tunnel_{i}_{name}", "tunnel", "box", pos, half))
        roof_half = (length / 2, width / 2 + t, t / 2) if along_x else (width / 2 + t, length / 2, t / 2)
        parts.append(Primitive(f"tunnel_{i}_roof", "tunnel", "box", (x, y, inner_h + t / 2), roof_half))
        return parts

    for field, make in zip(_FIELDS, (tunnel, wall, floating, pillar)):
        for i in range(config.active_count(field)):
            placer.place(field, i, make)
    return placer.placed


def _compiled_layout(fast, config: SceneConfig, rng: np.random.Generator) -> list[Primitive]:
    placer = _Placer(config, rng)
    counts = np.array([config.active_count(f) for f in _FIELDS], dtype=np.int64)
    ranges = np.array(
        [
            config.wall_length_range,
            config.wall_height_range,
            config.pillar_radius_range,
            config.floating_size_range,
            config.tunnel_length_range,
        ],
        dtype=float,
    )
    rows, failed_kind, failed_index = fast.generate(
        rng, counts, ranges, float(config.arena_size[2]), float(config.wall_thickness),
        np.array(config.tunnel_inner, dtype=float), placer.lo, placer.hi, GAP, TRIES // placer.CANDIDATES + 1,
        placer.CANDIDATES,
    )  # fmt: skip
    if failed_kind >= 0:
        placer.fail(_FIELDS[failed_kind], int(failed_index))
    out, seen = [], [0, 0, 0, 0]
    for row in rows.tolist():
        kind = int(row[0])
        if kind == 0:  # three parts per tunnel
            i, part = divmod(seen[0], 3)
            name = f"tunnel_{i}_{_TUNNEL_PARTS[part]}"
        else:
            name = f"{_KINDS[kind]}_{seen[kind]}"
        seen[kind] += 1
        shape = "cylinder" if _KINDS[kind] == "pillar" else "box"
        out.append(Primitive(name, _KINDS[kind], shape, tuple(row[1:4]), tuple(row[4:7]), row[7]))
    return out
