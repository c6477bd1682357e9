"""Motion models of the moving drones, vectorised over all movers.

Each mover is confined to an axis-aligned box of free space (its region, already shrunk by the mover's
radius), so whatever the model, it never passes through a static obstacle:
- ``bounce``: straight-line flight at constant speed, reflected at the region's faces;
- ``orbit``: a horizontal circle inscribed in the region, at constant speed;
- ``waypoints``: straight flight to random points of the region, a new one drawn on arrival.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from uav_mujoco.lattice.compiled import kernels

MODEL_CODES = {"bounce": 0, "orbit": 1, "waypoints": 2}


@dataclass(frozen=True)
class MoverPlan:
    """What the scene builder decides for one mover."""

    motion: str
    region_lo: tuple[float, float, float]
    region_hi: tuple[float, float, float]
    speed: float
    start: tuple[float, float, float]


class MoverSet:
    """State of all movers; :meth:`advance` moves them by ``dt`` seconds and returns their positions."""

    def __init__(self, plans: list[MoverPlan], seed: int):
        self.plans = list(plans)
        self._seed = seed
        n = len(self.plans)
        self.lo = np.array([p.region_lo for p in self.plans], dtype=float).reshape(n, 3)
        self.hi = np.array([p.region_hi for p in self.plans], dtype=float).reshape(n, 3)
        self.speed = np.array([p.speed for p in self.plans], dtype=float)
        codes = np.array([MODEL_CODES[p.motion] for p in self.plans], dtype=int)
        self._bounce = np.flatnonzero(codes == 0)
        self._orbit = np.flatnonzero(codes == 1)
        self._waypoint = np.flatnonzero(codes == 2)
        self.centre = 0.5 * (self.lo + self.hi)
        self.orbit_radius = np.minimum(self.hi[:, 0] - self.lo[:, 0], self.hi[:, 1] - self.lo[:, 1]) / 2.0
        self._initial: tuple | None = None
        self._rng: np.random.Generator  # drawn from ``seed`` by the first reset
        self.reset()

    def __len__(self) -> int:
        return len(self.plans)

    def reset(self) -> np.ndarray:
        """Back to the initial state (the same after every reset); returns the start positions."""
        if self._initial is not None:
            pos, vel, phase, target, rng_state = self._initial
            self.pos, self.vel, self.phase, self.target = pos.copy(), vel.copy(), phase.copy(), target.copy()
            self._rng.bit_generator.state = rng_state
            return self.pos.copy()
        self._rng = np.random.default_rng(self._seed)
        n = len(self.plans)
        self.pos = np.array([p.start for p in self.plans], dtype=float).reshape(n, 3)
        direction = self._rng.normal(size=(n, 3))
        direction /= np.linalg.norm(direction, axis=1, keepdims=True) + 1e-12
        # no motion along axes in which the region is flat
        direction[(self.hi - self.lo) < 1e-9] = 0.0
        direction /= np.linalg.norm(direction, axis=1, keepdims=True) + 1e-12
        self.vel = direction * self.speed[:, None]
        offset = self.pos[self._orbit] - self.centre[self._orbit]
        self.phase = np.arctan2(offset[:, 1], offset[:, 0]) if len(self._orbit) else np.zeros(0)
        self.target = self._draw_targets(self._waypoint)
        self._initial = (
            self.pos.copy(),
            self.vel.copy(),
            self.phase.copy(),
            self.target.copy(),
            self._rng.bit_generator.state,
        )
        return self.pos.copy()

    def _draw_targets(self, idx: np.ndarray) -> np.ndarray:
        return self.lo[idx] + self._rng.random((len(idx), 3)) * (self.hi[idx] - self.lo[idx])

    def advance(self, dt: float) -> np.ndarray:
        fast = kernels()
        if fast is not None:
            arrived = fast.advance_movers(
                self.pos, self.vel, self.lo, self.hi, self.speed, self.target, self.phase, self.centre,
                self.orbit_radius, self._bounce, self._orbit, self._waypoint, dt,
            )  # fmt: skip
            if arrived.any():
                self.target[arrived] = self._draw_targets(self._waypoint[arrived])
            return self.pos
        if len(self._bounce):
            self._advance_bounce(self._bounce, dt)
        if len(self._orbit):
            self._advance_orbit(self._orbit, dt)
        if len(self._waypoint):
            self._advance_waypoints(self._waypoint, dt)
        return self.pos

    def _advance_bounce(self, i: np.ndarray, dt: float) -> None:
        p = self.pos[i] + self.vel[i] * dt
        v = self.vel[i]
        lo, hi = self.lo[i], self.hi[i]
        over, under = p > hi, p < lo
        p = np.where(over, 2 * hi - p, p)
        p = np.where(under, 2 * lo - p, p)
        v = np.where(over | under, -v, v)
        self.pos[i] = np.clip(p, lo, hi)
        self.vel[i] = v

    def _advance_orbit(self, i: np.ndarray, dt: float) -> None:
        radius = self.orbit_radius[i]
        omega = np.where(radius > 1e-9, self.speed[i] / np.maximum(radius, 1e-9), 0.0)
        self.phase = self.phase + omega * dt
        self.pos[i, 0] = self.centre[i, 0] + radius * np.cos(self.phase)
        self.pos[i, 1] = self.centre[i, 1] + radius * np.sin(self.phase)

    def _advance_waypoints(self, i: np.ndarray, dt: float) -> None:
        delta = self.target - self.pos[i]
        dist = np.linalg.norm(delta, axis=1)
        step = self.speed[i] * dt
        arrived = dist <= step
        moved = self.pos[i] + delta * (step / np.maximum(dist, 1e-12))[:, None]
        self.pos[i] = np.where(arrived[:, None], self.target, moved)
        if arrived.any():
            self.target[arrived] = self._draw_targets(i[arrived])
