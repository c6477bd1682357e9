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


def uav_prefix(index: int) -> str:
    """The name prefix of UAV ``index``'s elements: ``uav`` for UAV 0 (the single-UAV scene's names),
    ``uav_1``, ``uav_2`` ... for the others (body ``uav_1``, joints ``uav_1_x``, actuators ``uav_1_vx``)."""
    return UAV_BODY if index == 0 else f"{UAV_BODY}_{index}"


UAV_COLOURS = (
    (0.15, 0.35, 0.9),
    (0.1, 0.7, 0.3),
    (0.75, 0.2, 0.75),
    (0.1, 0.7, 0.75),
    (0.85, 0.75, 0.1),
    (0.45, 0.3, 0.15),
    (0.55, 0.55, 0.55),
    (0.9, 0.35, 0.5),
)
"""Body colours of the UAVs by index (repeating): UAV 0 keeps the single-UAV scene's blue."""


def add_uav(spec: mujoco.MjSpec, config: UavConfig, pos=(0.0, 0.0, 0.0), index: int = 0) -> mujoco.MjsBody:
    """Add velocity-controlled UAV ``index`` (names from ``uav_prefix``) to ``spec``'s world body and return
    the body; its three actuators follow those already in ``spec``."""
    add_default_classes(spec)
    add_mesh_asset(spec, UAV_MESH, UAV_SPAN)
    visual, collision = spec.find_default("visual"), spec.find_default("collision")
    prefix = uav_prefix(index)
    body = spec.worldbody.add_body(name=prefix, pos=list(pos), gravcomp=1.0)
    for axis_name, axis in zip("xyz", _AXES):
        body.add_joint(name=f"{prefix}_{axis_name}", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=list(axis))
    body.add_geom(
        default=visual,
        name=f"{prefix}_visual",
        type=mujoco.mjtGeom.mjGEOM_MESH,
        meshname=UAV_MESH,
        rgba=[*UAV_COLOURS[index % len(UAV_COLOURS)], 1.0],
    )
    body.add_geom(
        default=collision,
        name=f"{prefix}_collision",
        type=mujoco.mjtGeom.mjGEOM_SPHERE,
        size=[config.collision_radius, 0, 0],
        mass=config.mass,
    )
    body.add_site(name=f"{prefix}_centre", size=[0.02, 0, 0])
    body.add_camera(name=f"{prefix}_fpv", pos=[0.1, 0, 0], xyaxes=[0, -1, 0, 0, 0, 1], fovy=90)
    body.add_camera(
        name=f"{prefix}_chase",
        pos=[-2.0, 0, 1.0],
        xyaxes=[0, -1, 0, 0.45, 0, 0.9],
        mode=mujoco.mjtCamLight.mjCAMLIGHT_TRACK,
        fovy=60,
    )
    force = config.mass * config.max_acceleration
    for axis_name in "xyz":
        actuator = spec.add_actuator(
            name=f"{prefix}_v{axis_name}", target=f"{prefix}_{axis_name}", trntype=mujoco.mjtTrn.mjTRN_JOINT
        )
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
