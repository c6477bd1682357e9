"""Rest-to-rest minimum-jerk moves: the reference a discrete step's velocity servos track.

A quintic per axis from the start state (position p0, velocity v0, acceleration 0) to the target at
rest (velocity 0, acceleration 0) after ``duration`` seconds; past the end it holds the target. From rest
the peak acceleration is 5.77 d / T^2 (d the distance per axis): a 0.5 m voxel in 0.32 s needs
28 m/s^2, inside the UAV's default force limit of 30 m/s^2 (3 g).
"""

from __future__ import annotations

import numpy as np


class MoveTrajectory:
    """Position, velocity and acceleration references of one move, evaluated at times ``t >= 0``."""

    def __init__(self, start, velocity, target, duration: float):
        if duration <= 0:
            raise ValueError(f"duration={duration!r} is invalid: must be > 0 s")
        p0, v0, p1 = (np.asarray(v, dtype=np.float64) for v in (start, velocity, target))
        T = float(duration)
        # x(t) = p0 + v0 t + c3 t^3 + c4 t^4 + c5 t^5 with x(T) = p1, x'(T) = 0, x''(T) = 0
        d = p1 - p0 - v0 * T
        self._c3 = (10 * d + 4 * v0 * T) / T**3
        self._c4 = (-15 * d - 7 * v0 * T) / T**4
        self._c5 = (6 * d + 3 * v0 * T) / T**5
        self._p0, self._v0, self._p1, self.duration = p0, v0, p1, T

    def at(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """References at a time (each (3,)) or at an array of n times (each (n, 3))."""
        scalar = np.ndim(t) == 0
        t = np.clip(np.atleast_1d(np.asarray(t, dtype=np.float64)), 0.0, self.duration)[:, None]
        c3, c4, c5 = self._c3, self._c4, self._c5
        pos = self._p0 + self._v0 * t + c3 * t**3 + c4 * t**4 + c5 * t**5
        vel = self._v0 + 3 * c3 * t**2 + 4 * c4 * t**3 + 5 * c5 * t**4
        acc = 6 * c3 * t + 12 * c4 * t**2 + 20 * c5 * t**3
        return (pos[0], vel[0], acc[0]) if scalar else (pos, vel, acc)
