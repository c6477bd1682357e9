"""The body that flies: how the physics part reads a UAV's state and turns its reference into actuator
controls, one small interface per kind of body.

``ServoBody`` is the three-servo point of ``scene/uav_body.py``: three slide joints whose velocity servos
take a velocity as their control. A body kind answers for every UAV of a scene at once (index ``i`` is UAV
``i``, 0 for the single-UAV env): its state (``position``, ``velocity``, ``place``), its controller
(``follow`` takes a step's reference, ``actions.StepReference``; ``command`` writes the actuator controls
of substep ``k`` from it and the state; ``hold`` leaves a UAV hovering where it is, ``stop`` pins it at
rest), and its collision geoms (``geoms``), which is all the physics step and the task ask of it. A body
with attitude and rotors (a quadrotor) is another kind with the same interface: its controller flies the
same references.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from uav_mujoco.env.actions import StepReference
from uav_mujoco.scene.build import Scene


class Body(Protocol):
    """What the physics part and the task read of the UAV bodies of one scene (``ServoBody`` is one)."""

    geoms: np.ndarray
    """(n,) the collision geom of each UAV."""

    def position(self, data, index: int) -> np.ndarray: ...
    def velocity(self, data, index: int) -> np.ndarray: ...
    def place(self, data, index: int, position, velocity) -> None: ...
    def follow(self, index: int, reference: StepReference) -> None: ...
    def command(self, data, index: int, k: int) -> None: ...
    def hold(self, data, index: int) -> None: ...
    def stop(self, data, index: int) -> None: ...


class ServoBody:
    """The velocity-servo UAVs of ``scene`` (``scene.uav_qpos_of`` and the other per-UAV addresses).

    Its controller flies a reference position, velocity and acceleration as the velocity command
    v_ref + tau * a_ref + ``position_gain`` * (p_ref - p): the reference velocity, the feedforward of the
    reference acceleration through the servo's first-order lag (tau = mass / ``velocity_gain``) and a
    proportional correction toward the reference position; a velocity reference is commanded as it is.
    The actuators' ctrlrange clamps the command to the UAV's max speed."""

    def __init__(self, scene: Scene, position_gain: float):
        self.qpos_of = scene.uav_qpos_of
        self.dof_of = scene.uav_dof_of
        self.ctrl_of = scene.uav_ctrl_of
        self.origin_of = scene.uav_origin_of
        self.geoms = scene.uav_geoms
        self._qpos = [_as_slice(row) for row in scene.uav_qpos_of]
        self._ctrl = [_as_slice(row) for row in scene.uav_ctrl_of]
        """Per UAV, its joints' qpos and its actuators' ctrl as slices where they are contiguous (they are for
        the bodies ``scene/fleet.py`` adds): a slice reads and writes faster than an index array."""
        self._offset = [origin if np.any(origin) else None for origin in scene.uav_origin_of]
        """Per UAV, its body's origin where it is not the world's (UAV 0's is): added to its joints' values."""
        uav = scene.config.uav
        self.gain = float(position_gain)
        self.lag = uav.mass / uav.velocity_gain
        self._feed: list[np.ndarray | None] = [None] * len(self.geoms)
        """Per UAV, the feedback-free part of each substep's command (None: a velocity held)."""
        self._velocity: list[np.ndarray] = [np.zeros(3)] * len(self.geoms)

    def position(self, data, index: int) -> np.ndarray:
        """UAV ``index``'s centre in world coordinates (m): its slide joints plus the body's origin (a copy)."""
        offset = self._offset[index]
        joints = data.qpos[self._qpos[index]]
        return joints.copy() if offset is None else joints + offset

    def velocity(self, data, index: int) -> np.ndarray:
        """UAV ``index``'s velocity in m/s."""
        return data.qvel[self.dof_of[index]].copy()

    def place(self, data, index: int, position, velocity) -> None:
        """Put UAV ``index`` at ``position`` (m, world) moving at ``velocity``; poses follow at the next
        ``mj_forward`` or ``mj_kinematics``."""
        data.qpos[self.qpos_of[index]] = np.asarray(position, dtype=np.float64) - self.origin_of[index]
        data.qvel[self.dof_of[index]] = np.asarray(velocity, dtype=np.float64)

    def follow(self, index: int, reference: StepReference) -> None:
        """Plan UAV ``index``'s commands for a step flying ``reference``."""
        if reference.position is None or reference.acceleration is None:
            self._feed[index], self._velocity[index] = None, reference.velocity
        else:
            self._feed[index] = reference.velocity + self.lag * reference.acceleration + self.gain * reference.position

    def command(self, data, index: int, k: int) -> None:
        """The velocity command of substep ``k`` of the step ``follow`` planned, from the UAV's position now."""
        feed = self._feed[index]
        if feed is None:
            data.ctrl[self._ctrl[index]] = self._velocity[index]
            return
        joints, offset = data.qpos[self._qpos[index]], self._offset[index]  # position(), without its copy
        data.ctrl[self._ctrl[index]] = feed[k] - self.gain * (joints if offset is None else joints + offset)

    def hold(self, data, index: int) -> None:
        """Command zero velocity: the UAV hovers where it is."""
        data.ctrl[self.ctrl_of[index]] = 0.0

    def stop(self, data, index: int) -> None:
        """Zero velocity and zero command: the UAV stays where it is from now on."""
        data.ctrl[self.ctrl_of[index]] = 0.0
        data.qvel[self.dof_of[index]] = 0.0


def _as_slice(indices: np.ndarray) -> slice | np.ndarray:
    """``indices`` as the slice they span where they are consecutive, else as they are."""
    first = int(indices[0])
    if np.array_equal(indices, np.arange(first, first + len(indices))):
        return slice(first, first + len(indices))
    return indices
