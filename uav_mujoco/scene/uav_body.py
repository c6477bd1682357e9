"""The UAV as a MuJoCo body: visual mesh, collision sphere, three slide joints with velocity servos.

Visual and collision geoms use default classes as Menagerie models do: class ``visual`` (group 2, no
contacts, no mass) and class ``collision`` (group 3, contacts, carries the mass).
"""

from __future__ import annotations

import mujoco

from uav_mujoco.scene.config import UavConfig
from uav_mujoco.scene.meshes import quadrotor_stl

UAV_BODY = "uav"
UAV_COLLISION = "uav_collision"
UAV_MESH = "uav_frame"
UAV_JOINTS = ("uav_x", "uav_y", "uav_z")
UAV_ACTUATORS = ("uav_vx", "uav_vy", "uav_vz")
UAV_SPAN = 0.34
MOVER_SPAN = 0.42
MOVER_MESH = "mover_frame"
_AXES = ((1, 0, 0), (0, 1, 0), (0, 0, 1))


def add_default_classes(spec: mujoco.MjSpec) -> None:
    """Add the ``visual`` and ``collision`` default classes (once per spec)."""
    if spec.find_default("visual") is not None:
        return
    visual = spec.add_default("visual", spec.default)
    visual.geom.contype = 0
    visual.geom.conaffinity = 0
    visual.geom.group = 2
    visual.geom.density = 0
    collision = spec.add_default("collision", spec.default)
    collision.geom.group = 3
    collision.geom.rgba = [0.5, 0.5, 0.5, 0.3]


def add_mesh_asset(spec: mujoco.MjSpec, name: str, span: float) -> None:
    if spec.mesh(name) is not None:
        return
    filename = f"{name}.stl"
    spec.assets = {**spec.assets, filename: quadrotor_stl(span)}
    spec.add_mesh(name=name, file=filename)


def add_uav(spec: mujoco.MjSpec, config: UavConfig, pos=(0.0, 0.0, 0.0)) -> mujoco.MjsBody:
    """Add the velocity-controlled UAV to ``spec``'s world body and return the body."""
    add_default_classes(spec)
    add_mesh_asset(spec, UAV_MESH, UAV_SPAN)
    visual, collision = spec.find_default("visual"), spec.find_default("collision")
    body = spec.worldbody.add_body(name=UAV_BODY, pos=list(pos), gravcomp=1.0)
    for name, axis in zip(UAV_JOINTS, _AXES):
        body.add_joint(name=name, type=mujoco.mjtJoint.mjJNT_SLIDE, axis=list(axis))
    body.add_geom(
        default=visual,
        name="uav_visual",
        type=mujoco.mjtGeom.mjGEOM_MESH,
        meshname=UAV_MESH,
        rgba=[0.15, 0.35, 0.9, 1.0],
    )
    body.add_geom(
        default=collision,
        name=UAV_COLLISION,
        type=mujoco.mjtGeom.mjGEOM_SPHERE,
        size=[config.collision_radius, 0, 0],
        mass=config.mass,
    )
    body.add_site(name="uav_centre", size=[0.02, 0, 0])
    body.add_camera(name="uav_fpv", pos=[0.1, 0, 0], xyaxes=[0, -1, 0, 0, 0, 1], fovy=90)
    body.add_camera(
        name="uav_chase",
        pos=[-2.0, 0, 1.0],
        xyaxes=[0, -1, 0, 0.45, 0, 0.9],
        mode=mujoco.mjtCamLight.mjCAMLIGHT_TRACK,
        fovy=60,
    )
    force = config.mass * config.max_acceleration
    for name, joint in zip(UAV_ACTUATORS, UAV_JOINTS):
        actuator = spec.add_actuator(name=name, target=joint, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        actuator.set_to_velocity(kv=config.velocity_gain)
        actuator.ctrllimited = 1
        actuator.ctrlrange = [-config.max_speed, config.max_speed]
        actuator.forcelimited = 1
        actuator.forcerange = [-force, force]
    return body


def add_mover(spec: mujoco.MjSpec, index: int, radius: float, pos) -> mujoco.MjsBody:
    """Add moving drone ``mover_{index}``: a mocap body with a quadrotor visual and a collision sphere."""
    add_default_classes(spec)
    add_mesh_asset(spec, MOVER_MESH, MOVER_SPAN)
    visual, collision = spec.find_default("visual"), spec.find_default("collision")
    body = spec.worldbody.add_body(name=f"mover_{index}", mocap=True, pos=list(pos))
    body.add_geom(
        default=visual,
        name=f"mover_{index}_visual",
        type=mujoco.mjtGeom.mjGEOM_MESH,
        meshname=MOVER_MESH,
        rgba=[0.9, 0.45, 0.1, 1.0],
    )
    body.add_geom(default=collision, name=f"mover_{index}", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[radius, 0, 0])
    return body


def configure_physics(spec: mujoco.MjSpec, timestep: float) -> None:
    """Stable integration for stiff velocity servos; gravity stays on (the UAV body has gravcomp)."""
    spec.option.timestep = timestep
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
