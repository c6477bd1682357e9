"""The physics part of a step, shared by the single- and multi-UAV envs: the MuJoCo model and data, the
UAV bodies, the substep loop with the movers' advance, and the contacts of each UAV and their kinds.

It knows nothing of rewards, goals or observations (``task.NavTask`` does). One control step is
``fly(references)``: each flying UAV ``i`` follows ``references[i]`` (an ``actions.StepReference``, what
the action modes plan), which its body's controller turns into actuator controls before every substep.
A UAV that touches anything stops flying at that substep (``Flown.collision`` names what it hit,
``Flown.crashes`` where it was and its contacts) and is pinned where it hit while the others fly on; the
loop ends early once none flies. This is the one module that calls ``mujoco.mj_step``.
"""

from __future__ import annotations

from typing import Callable, NamedTuple

import mujoco
import numpy as np

from uav_mujoco.env.actions import StepReference
from uav_mujoco.env.body import ServoBody
from uav_mujoco.scene.build import KIND_DYNAMIC, Scene

MOVER_UPDATE = 0.1
"""Seconds between mover position updates within a step: a mover (at most ~1 m/s) jumps at most 0.1 m,
less than the 0.4 m contact distance of a mover and the UAV, so it cannot pass through the UAV unseen."""

COLLISION_PRIORITY = {"none": 0, "static": 1, "dynamic": 2, "uav": 3}
"""When a UAV touches several things in one substep, the kind reported (a UAV–UAV hit ends the other too)."""


class Crash(NamedTuple):
    position: np.ndarray
    """The UAV's centre when it hit (m, world)."""
    contacts: list[tuple[int, np.ndarray]]
    """(the other geom, the world contact point) of each of its contacts then."""


class Flown(NamedTuple):
    """What one control step did to the UAVs that flew in it."""

    collision: dict[int, str]
    """Per UAV that flew: 'none', or what it hit ('static', 'dynamic', 'uav'; ``COLLISION_PRIORITY``)."""
    crashes: dict[int, Crash]
    """Per UAV that hit something: where it was and its contacts then."""


def uav_contacts(data: mujoco.MjData, own: int) -> list[tuple[int, np.ndarray]]:
    """(the other geom, the world contact point) of each contact geom ``own`` is in now."""
    pairs, points = data.contact.geom[: data.ncon], data.contact.pos[: data.ncon]
    mine = np.flatnonzero((pairs == own).any(axis=1))
    return [(int(pairs[i, 1] if pairs[i, 0] == own else pairs[i, 0]), points[i].copy()) for i in mine]


def collision_kinds(
    data: mujoco.MjData, geom_kind: np.ndarray, uav_of_geom: np.ndarray, collision: dict[int, str], flying: list[int]
) -> list[int]:
    """Record the contacts of the ``flying`` UAVs into ``collision`` (UAV index -> kind, the highest of
    ``COLLISION_PRIORITY`` kept) and return those that collided in this substep. ``uav_of_geom``: per geom,
    the UAV whose collision geom it is, or -1."""
    pairs = data.contact.geom[: data.ncon]
    owner = uav_of_geom[pairs]
    crashed: list[int] = []
    for (g1, g2), (a, b) in zip(pairs, owner):
        for me, other_geom, other_uav in ((a, g2, b), (b, g1, a)):
            if me < 0 or me not in flying:
                continue
            if other_uav >= 0:
                kind = "uav"
            else:
                kind = "dynamic" if geom_kind[other_geom] == KIND_DYNAMIC else "static"
            if COLLISION_PRIORITY[kind] > COLLISION_PRIORITY[collision[me]]:
                collision[me] = kind
            if me not in crashed:
                crashed.append(me)
    return crashed


class UavPhysics:
    """The MuJoCo side of one arena: ``scene``'s model, its data, its UAV bodies and the substep loop.

    ``substeps`` physics steps make one control step; ``substep_times`` are their ends in seconds from the
    step's start (what the action modes plan their references over); ``position_gain`` is the body's
    controller's (``EnvConfig.position_gain``)."""

    def __init__(self, scene: Scene, substeps: int, position_gain: float):
        self.scene = scene
        self.model = scene.model
        self.data = mujoco.MjData(scene.model)
        self.body = ServoBody(scene, position_gain)
        self.substeps = substeps
        self.dt = dt = float(scene.model.opt.timestep)
        self.substep_times = dt * np.arange(1, substeps + 1)
        self._mover_every = max(1, int(round(MOVER_UPDATE / dt)))
        self._uav_of_geom = np.full(scene.model.ngeom, -1, dtype=int)
        self._uav_of_geom[self.body.geoms] = np.arange(len(self.body.geoms))

    def use_scene(self, scene: Scene) -> None:
        """Take ``scene``, a new layout on this same model (``scene.reuse``): only the static map changed."""
        assert scene.model is self.model, "a scene on another model needs a new UavPhysics"
        self.scene = scene

    # -- state ---------------------------------------------------------------------------------------
    def reset(self, starts: list[np.ndarray], goals: list[np.ndarray], movers: np.ndarray) -> None:
        """A fresh episode: every UAV at rest at its start, the goal markers at the goals, the movers at
        ``movers``; poses computed."""
        model, data, scene = self.model, self.data, self.scene
        mujoco.mj_resetData(model, data)
        for i, (start, goal) in enumerate(zip(starts, goals)):
            data.qpos[scene.uav_qpos_of[i]] = start - scene.uav_origin_of[i]
            data.mocap_pos[scene.goal_mocap_of[i]] = goal
        if len(scene.mover_mocap):
            data.mocap_pos[scene.mover_mocap] = movers
        mujoco.mj_forward(model, data)

    def position(self, index: int) -> np.ndarray:
        """UAV ``index``'s centre in world coordinates (m)."""
        return self.body.position(self.data, index)

    def velocity(self, index: int) -> np.ndarray:
        """UAV ``index``'s velocity in m/s."""
        return self.body.velocity(self.data, index)

    def place(self, index: int, position, velocity=(0.0, 0.0, 0.0)) -> None:
        """Put UAV ``index`` at ``position`` with ``velocity`` and compute the poses."""
        self.body.place(self.data, index, position, velocity)
        mujoco.mj_forward(self.model, self.data)

    def park(self, indices: list[int], positions: list[np.ndarray]) -> None:
        """Move UAVs ``indices`` to ``positions``, at rest and with their commands zeroed, so they stay there."""
        for i, position in zip(indices, positions):
            self.body.stop(self.data, i)
            self.body.place(self.data, i, position, (0.0, 0.0, 0.0))
        if indices:
            mujoco.mj_kinematics(self.model, self.data)

    def hold(self, index: int) -> None:
        """UAV ``index`` hovers where it is from now on."""
        self.body.hold(self.data, index)

    def kinematics(self) -> None:
        """Bring body and geom poses to the current qpos (after a state was written by hand)."""
        mujoco.mj_kinematics(self.model, self.data)

    # -- one control step ----------------------------------------------------------------------------
    def fly(self, references: dict[int, StepReference], on_substep: Callable[[], None] | None = None) -> Flown:
        """Fly each UAV of ``references`` by its reference for ``substeps`` physics steps, the movers
        advancing every ``MOVER_UPDATE`` s; ``on_substep`` is called after every substep, with the poses at
        qpos. Ends early when every UAV has hit something; poses are at qpos when it returns."""
        model, data, scene, body = self.model, self.data, self.scene, self.body
        flying = list(references)
        for i, reference in references.items():
            body.follow(i, reference)
        collision = {i: "none" for i in flying}
        crashes: dict[int, Crash] = {}
        movers, every = len(scene.mover_mocap) > 0, self._mover_every
        for k in range(self.substeps):
            if movers and k % every == 0:
                data.mocap_pos[scene.mover_mocap] = scene.movers.advance(min(every, self.substeps - k) * self.dt)
            for i in flying:
                body.command(data, i, k)
            mujoco.mj_step(model, data)
            if on_substep is not None:
                mujoco.mj_kinematics(model, data)  # the hook sees the poses at qpos (mj_step leaves its start's)
                on_substep()
            if data.ncon:
                crashed = collision_kinds(data, scene.geom_kind, self._uav_of_geom, collision, flying)
                for i in crashed:
                    flying.remove(i)
                    crashes[i] = Crash(body.position(data, i), uav_contacts(data, int(body.geoms[i])))
                if not flying:
                    break
                for i in crashed:  # it stays where it hit until the step ends
                    body.stop(data, i)
        # mj_step leaves body and geom poses at the last substep's start: bring them to qpos, so that the
        # maps (built from data.xpos) are centred on the voxel obs["offset"] is measured in
        mujoco.mj_kinematics(model, data)
        return Flown(collision, crashes)
