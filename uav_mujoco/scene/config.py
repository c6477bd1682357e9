"""Frozen configuration of a procedural scene: arena, obstacles, moving drones and the UAV body."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from uav_mujoco.errors import check_choice, check_int_range, check_positive, check_range_pair, check_vector, fail

SCENE_KINDS = ("empty", "static", "complex")
MOTION_MODELS = ("bounce", "orbit", "waypoints")
# The obstacle counts each scene kind builds, with their defaults; other counts are ignored
# (see SceneConfig.active_count). A count left at None takes the kind's default.
KIND_DEFAULTS = {
    "empty": {},
    "static": {"n_walls": 4, "n_pillars": 6},
    "complex": {"n_walls": 3, "n_pillars": 4, "n_floating": 5, "n_tunnels": 2},
}
COUNT_FIELDS = ("n_walls", "n_pillars", "n_floating", "n_tunnels")
# Largest share of the arena floor that obstacle footprints (at their largest size) may cover.
MAX_FOOTPRINT_SHARE = 0.3
# Bounds that keep a scene's lattice and physics affordable; checked before anything is allocated.
MAX_UAVS = 64
"""The most learning UAVs one scene holds."""
MAX_VOXELS = 1_000_000
MIN_VOXEL_SIZE = 0.05
TIMESTEP_RANGE = (0.001, 0.05)


@dataclass(frozen=True)
class UavConfig:
    """The velocity-controlled quadrotor body."""

    mass: float = 1.0
    """Total mass in kg (carried by the collision geom; the visual mesh has no mass)."""
    collision_radius: float = 0.15
    """Radius of the collision sphere in m (the visual frame spans about 0.34 m)."""
    velocity_gain: float = 40.0
    """Velocity-servo gain kv in N/(m/s): the commanded velocity is tracked with time constant mass/kv."""
    max_acceleration: float = 30.0
    """Force limit of each axis actuator, as an acceleration in m/s^2 (force = mass * this)."""
    max_speed: float = 4.0
    """Largest commanded speed per axis in m/s (actuator ctrlrange)."""

    def __post_init__(self) -> None:
        for name in ("mass", "collision_radius", "velocity_gain", "max_acceleration", "max_speed"):
            check_positive("UavConfig", name, getattr(self, name))


@dataclass(frozen=True)
class SceneConfig:
    """A procedural scene. Lengths in metres; the arena spans x, y in [-size/2, size/2], z in [0, height]."""

    kind: str = "empty"
    """'empty' (void volume), 'static' (walls and pillars) or 'complex' (adds floating boxes and tunnels)."""
    arena_size: tuple[float, float, float] = (10.0, 10.0, 4.0)
    """Inner size (x, y, z) of the closed arena in m."""
    voxel_size: float = 0.5
    """Edge of one voxel of the occupancy grid in m (the UAV's local map uses the same lattice)."""
    n_walls: int | None = None
    """Interior walls (static: 4, complex: 3 by default): thin floor-standing boxes, some low enough to fly
    over, never spanning the arena."""
    n_pillars: int | None = None
    """Floor-to-ceiling cylinders (static: 6, complex: 4 by default)."""
    n_floating: int | None = None
    """Floating boxes (complex kind, 5 by default) with free space above and below."""
    n_tunnels: int | None = None
    """Tunnels (complex kind, 2 by default): passages closed on both sides and on top, open at both ends."""
    wall_length_range: tuple[float, float] = (2.0, 5.0)
    wall_height_range: tuple[float, float] = (1.5, 4.0)
    """Wall heights in m; walls lower than the arena can be flown over."""
    wall_thickness: float = 0.2
    pillar_radius_range: tuple[float, float] = (0.15, 0.35)
    floating_size_range: tuple[float, float] = (0.5, 1.0)
    """Edge lengths of floating boxes in m (each box has a random yaw)."""
    tunnel_length_range: tuple[float, float] = (2.0, 3.0)
    tunnel_inner: tuple[float, float] = (1.0, 1.0)
    """Inner (width, height) of a tunnel in m."""
    n_movers: int = 0
    """Moving drones (mocap bodies); the paper uses 0, 4 and 10."""
    mover_motions: tuple[str, ...] = MOTION_MODELS
    """Motion models the movers cycle through: 'bounce', 'orbit', 'waypoints'."""
    mover_speed_range: tuple[float, float] = (0.3, 1.0)
    """Mover speeds in m/s, drawn uniformly per mover."""
    mover_radius: float = 0.25
    """Radius of a mover's collision sphere in m."""
    n_uavs: int = 1
    """Learning UAVs in the arena: 1 for the single-UAV env; more for the multi-UAV env (``uav_mujoco.multi``)."""
    uav_spacing: float = 1.0
    """Least distance in m between any two of the UAVs' starts and goals (with several UAVs)."""
    uav: UavConfig = field(default_factory=UavConfig)
    timestep: float = 0.02
    """Physics timestep in s (implicitfast integrator)."""

    def __post_init__(self) -> None:
        owner = "SceneConfig"
        check_choice(owner, "kind", self.kind, SCENE_KINDS)
        check_vector(owner, "arena_size", self.arena_size)
        object.__setattr__(self, "arena_size", tuple(float(v) for v in self.arena_size))
        check_positive(owner, "voxel_size", self.voxel_size)
        if self.voxel_size < MIN_VOXEL_SIZE:
            fail(owner, "voxel_size", self.voxel_size, f"must be >= {MIN_VOXEL_SIZE:g} m")
        sx, sy, sz = self.arena_size
        voxels = math.prod(math.ceil(side / self.voxel_size - 1e-9) for side in self.arena_size)
        if voxels > MAX_VOXELS:
            fail(
                owner,
                "arena_size",
                self.arena_size,
                f"with voxel_size={self.voxel_size:g} m the lattice would hold {voxels:,} voxels; at most "
                f"{MAX_VOXELS:,} are allowed: shrink the arena or use larger voxels",
            )
        if min(sx, sy, sz) < 3 * self.voxel_size:
            fail(owner, "arena_size", self.arena_size, f"each side must be >= 3 voxels ({3 * self.voxel_size:g} m)")
        for name in COUNT_FIELDS:
            if getattr(self, name) is not None:
                check_int_range(owner, name, getattr(self, name), 0)
        check_int_range(owner, "n_movers", self.n_movers, 0)
        check_positive(owner, "uav_spacing", self.uav_spacing)
        check_int_range(owner, "n_uavs", self.n_uavs, 1, MAX_UAVS)
        if self.n_uavs > self.max_uavs():
            fail(
                owner,
                "n_uavs",
                self.n_uavs,
                f"at most {self.max_uavs()} UAVs' starts and goals fit {self.uav_spacing:g} m apart in this arena: "
                "use fewer UAVs, a larger arena or a smaller uav_spacing",
            )
        for name in (
            "wall_length_range",
            "wall_height_range",
            "pillar_radius_range",
            "floating_size_range",
            "tunnel_length_range",
            "mover_speed_range",
        ):
            check_range_pair(owner, name, getattr(self, name))
        check_vector(owner, "tunnel_inner", self.tunnel_inner, 2)
        check_positive(owner, "wall_thickness", self.wall_thickness)
        check_positive(owner, "mover_radius", self.mover_radius)
        check_positive(owner, "timestep", self.timestep)
        if not TIMESTEP_RANGE[0] <= self.timestep <= TIMESTEP_RANGE[1]:
            fail(
                owner,
                "timestep",
                self.timestep,
                f"must be in [{TIMESTEP_RANGE[0]:g}, {TIMESTEP_RANGE[1]:g}] s (implicitfast with stiff servos)",
            )
        if self.wall_length_range[1] > 0.8 * min(sx, sy):
            fail(
                owner,
                "wall_length_range",
                self.wall_length_range,
                f"high must be <= {0.8 * min(sx, sy):g} m (80 % of the arena side) so that routes around walls exist",
            )
        if self.floating_size_range[1] > sz - 2.0:
            fail(
                owner,
                "floating_size_range",
                self.floating_size_range,
                f"high must be <= {sz - 2.0:g} m so that 1 m stays free above and below a floating box",
            )
        tw, th = self.tunnel_inner
        if th + 0.2 > sz - 0.5:
            fail(owner, "tunnel_inner", self.tunnel_inner, f"height must be <= {sz - 0.7:g} m to fit under the ceiling")
        if not isinstance(self.mover_motions, tuple) or not self.mover_motions:
            fail(owner, "mover_motions", self.mover_motions, f"must be a non-empty tuple of {MOTION_MODELS}")
        for motion in self.mover_motions:
            check_choice(owner, "mover_motions", motion, MOTION_MODELS)
        if 2 * self.mover_radius > min(sx, sy, sz) / 2:
            fail(owner, "mover_radius", self.mover_radius, f"must be <= {min(sx, sy, sz) / 4:g} m for this arena")
        share = self.footprint_share()
        if share > MAX_FOOTPRINT_SHARE:
            fail(
                owner,
                self._largest_footprint_field(),
                self.active_count(self._largest_footprint_field()),
                f"obstacles would cover {share:.0%} of the floor at their largest size; at most "
                f"{MAX_FOOTPRINT_SHARE:.0%} fits with free routes: lower the counts or the sizes",
            )
        if self.n_movers > self.max_movers():
            fail(owner, "n_movers", self.n_movers, f"at most {self.max_movers()} movers fit in this arena")

    def active_count(self, name: str) -> int:
        """The count of an element kind that this scene kind builds (0 for kinds it does not build).

        A count left at None takes the kind's default, so ``replace(config, kind=...)`` keeps working."""
        if name not in KIND_DEFAULTS[self.kind]:
            return 0
        value = getattr(self, name)
        return KIND_DEFAULTS[self.kind][name] if value is None else value

    def _footprints(self) -> dict[str, float]:
        tw, _ = self.tunnel_inner
        return {
            "n_walls": self.active_count("n_walls") * self.wall_length_range[1] * self.wall_thickness,
            "n_pillars": self.active_count("n_pillars") * math.pi * self.pillar_radius_range[1] ** 2,
            "n_floating": self.active_count("n_floating") * self.floating_size_range[1] ** 2,
            "n_tunnels": self.active_count("n_tunnels") * self.tunnel_length_range[1] * (tw + 0.4),
        }

    def footprint_share(self) -> float:
        sx, sy, _ = self.arena_size
        return sum(self._footprints().values()) / (sx * sy)

    def _largest_footprint_field(self) -> str:
        footprints = self._footprints()
        return max(footprints, key=lambda name: footprints[name])

    def max_uavs(self) -> int:
        """UAVs whose starts and goals fit ``uav_spacing`` apart: half the points of a lattice of that spacing
        kept half a spacing inside the arena (an upper bound; obstacles may leave room for fewer)."""
        d = self.uav_spacing
        points = math.prod(max(0, math.floor((side - d) / d + 1e-9) + 1) for side in self.arena_size)
        return min(MAX_UAVS, points // 2)

    def max_movers(self) -> int:
        """Movers need a free region each; allow one per 2 m^2 of floor."""
        sx, sy, _ = self.arena_size
        return int(sx * sy / 2.0)
