"""The body that flies: how the physics part reads a UAV's state and turns its reference into actuator
controls, one small interface per kind of body.

``ServoBody`` is the three-servo point of ``scene/uav_body.py``: three slide joints whose velocity servos
take the reference velocity as their control, so a reference is flown as it is given. A body kind answers
for every UAV of a scene at once (index ``i`` is UAV ``i``, 0 for the single-UAV env): its state
(``position``, ``velocity``, ``place``), its control (``command`` writes the actuator controls of one
reference, ``hold`` leaves a UAV hovering where it is, ``stop`` pins it at rest), and its collision geoms
(``geoms``), which is all the physics step and the task ask of it.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from uav_mujoco.scene.build import Scene


class Body(Protocol):
    """What the physics part and the task read of the UAV bodies of one scene (``ServoBody`` is one)."""

    geoms: np.ndarray
    """(n,) the collision geom of each UAV."""

    def position(self, data, index: int) -> np.ndarray: ...
    def velocity(self, data, index: int) -> np.ndarray: ...
    def place(self, data, index: int, position, velocity) -> None: ...
    def command(self, data, index: int, reference: np.ndarray) -> None: ...
    def hold(self, data, index: int) -> None: ...
    def stop(self, data, index: int) -> None: ...


class ServoBody:
    """The velocity-servo UAVs of ``scene`` (``scene.uav_qpos_of`` and the other per-UAV addresses)."""

    def __init__(self, scene: Scene):
        self.qpos_of = scene.uav_qpos_of
        self.dof_of = scene.uav_dof_of
        self.ctrl_of = scene.uav_ctrl_of
        self.origin_of = scene.uav_origin_of
        self.geoms = scene.uav_geoms

    def position(self, data, index: int) -> np.ndarray:
        """UAV ``index``'s centre in world coordinates (m): its slide joints plus the body's origin."""
        return data.qpos[self.qpos_of[index]] + self.origin_of[index]

    def velocity(self, data, index: int) -> np.ndarray:
        """UAV ``index``'s velocity in m/s."""
        return data.qvel[self.dof_of[index]].copy()

    def place(self, data, index: int, position, velocity) -> None:
        """Put UAV ``index`` at ``position`` (m, world) moving at ``velocity``; poses follow at the next
        ``mj_forward`` or ``mj_kinematics``."""
        data.qpos[self.qpos_of[index]] = np.asarray(position, dtype=np.float64) - self.origin_of[index]
        data.qvel[self.dof_of[index]] = np.asarray(velocity, dtype=np.float64)

    def command(self, data, index: int, reference: np.ndarray) -> None:
        """Fly ``reference``, a velocity in m/s (the servos' ctrlrange clamps it to the max speed)."""
        data.ctrl[self.ctrl_of[index]] = reference

    def hold(self, data, index: int) -> None:
        """Command zero velocity: the UAV hovers where it is."""
        data.ctrl[self.ctrl_of[index]] = 0.0

    def stop(self, data, index: int) -> None:
        """Zero velocity and zero command: the UAV stays where it is from now on."""
        data.ctrl[self.ctrl_of[index]] = 0.0
        data.qvel[self.dof_of[index]] = 0.0
