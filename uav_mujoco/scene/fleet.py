"""The learning UAVs of a scene beyond the first (``SceneConfig.n_uavs``): their bodies and goal markers in
the MjSpec, where they wait outside the arena, and their handles in the compiled model."""

from __future__ import annotations

import mujoco
import numpy as np

from uav_mujoco.scene.config import SceneConfig
from uav_mujoco.scene.uav_body import UAV_COLOURS, add_uav, uav_prefix


def goal_name(index: int) -> str:
    """The mocap body marking UAV ``index``'s goal: ``goal`` for UAV 0, ``goal_1`` ... for the others."""
    return "goal" if index == 0 else f"goal_{index}"


def parking_position(config: SceneConfig, index: int) -> tuple[float, float, float]:
    """Where UAV ``index`` waits outside the closed arena, apart from every geom (before its episode places
    it, and after a crash takes it out of the arena)."""
    return (config.arena_size[0] + 2.0 * index, 0.0, -config.arena_size[2] - 2.0)


def add_fleet(spec: mujoco.MjSpec, config: SceneConfig) -> None:
    """UAVs 1 ... n_uavs-1 and their goal markers, added after everything else: a one-UAV scene keeps its
    model. Each waits at its parking position (its qpos 0)."""
    for i in range(1, config.n_uavs):
        add_uav(spec, config.uav, pos=parking_position(config, i), index=i)
        marker = spec.worldbody.add_body(name=goal_name(i), mocap=True, pos=list(parking_position(config, i)))
        marker.add_geom(
            default=spec.find_default("visual"),
            name=f"goal_{i}_marker",
            type=mujoco.mjtGeom.mjGEOM_SPHERE,
            size=[0.15, 0, 0],
            rgba=[*UAV_COLOURS[i % len(UAV_COLOURS)], 0.6],
        )


def fleet_handles(config: SceneConfig, model: mujoco.MjModel) -> dict[str, np.ndarray]:
    """Per UAV: body, collision geom, qpos / dof / ctrl addresses, position at qpos 0, goal mocap index."""
    n = config.n_uavs
    prefixes = [uav_prefix(i) for i in range(n)]
    joints = [[model.joint(f"{p}_{a}") for a in "xyz"] for p in prefixes]
    return dict(
        uav_bodies=np.array([model.body(p).id for p in prefixes], dtype=int),
        uav_geoms=np.array([model.geom(f"{p}_collision").id for p in prefixes], dtype=int),
        uav_qpos_of=np.array([[int(j.qposadr[0]) for j in row] for row in joints], dtype=int),
        uav_dof_of=np.array([[int(j.dofadr[0]) for j in row] for row in joints], dtype=int),
        uav_ctrl_of=np.array([[model.actuator(f"{p}_v{a}").id for a in "xyz"] for p in prefixes], dtype=int),
        uav_origin_of=np.array([parking_position(config, i) if i else (0.0, 0.0, 0.0) for i in range(n)]),
        goal_mocap_of=np.array([model.body_mocapid[model.body(goal_name(i)).id] for i in range(n)], dtype=int),
    )
