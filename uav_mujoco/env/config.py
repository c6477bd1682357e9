"""Frozen configuration of the navigation environment and the paper's Table III permutations."""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field, replace
from typing import Any

from uav_mujoco.env.actions import MODE_NAMES, WAYPOINT_ORIGINS, check_algorithm, paper_action_mode
from uav_mujoco.env.rewards import RewardConfig
from uav_mujoco.env.sensor import MapConfig
from uav_mujoco.env.shield import VelocityLimits
from uav_mujoco.errors import check_choice, check_int_range, check_non_negative, check_positive, fail
from uav_mujoco.scene.config import SceneConfig

DEFAULT_PERIODS = {"discrete": 0.4, "continuous": 0.2, "waypoint": 0.4}
"""Seconds per step by action mode. A discrete move of one voxel (0.5 m per axis) must start and end at
rest: with the default 3 g force limit a minimum-jerk move needs about 0.32 s, plus time to settle."""
MAX_CONTROL_PERIOD = 5.0
MAX_SUBSTEPS = 500


@dataclass(frozen=True)
class EnvConfig:
    """One navigation task: a scene, the sensor, the episode rules and the reward scales."""

    scene: SceneConfig = field(default_factory=SceneConfig)
    map: MapConfig = field(default_factory=MapConfig)
    reward: RewardConfig = field(default_factory=RewardConfig)
    action_mode: str = "discrete"
    """'discrete' (Discrete(27), DQN and PPO), 'continuous' (Box(-1, 1, (3,)) velocity command, DDPG) or
    'waypoint' (Box(-1, 1, (3,)): a rest-to-rest move of u voxels per axis, Eq. 1 with a continuous dP)."""
    waypoint_origin: str = "position"
    """Waypoint mode: where the move u * voxel size starts, 'position' (the UAV's) or 'voxel' (the centre of
    the voxel it is in, as a discrete move: the target then depends only on what the agent observes)."""
    waypoint_snap: bool = False
    """Waypoint mode from the voxel centre: round u to the nearest of -1, 0, 1 per axis, so that every move
    ends on a voxel centre as a discrete move does (a continuous actor over the 27 discrete moves)."""
    target_distance: float = 4.0
    """Straight-line start-goal distance in m (Table III: 4 or 7)."""
    distance_tolerance: float = 0.25
    """Allowed deviation of the start-goal distance in m."""
    goal_epsilon: float = 0.3
    """Success when the UAV's centre is closer than this to the goal, in m."""
    spawn_clearance: float = 0.5
    """Least distance in m from the start and goal points to any occupied voxel."""
    mover_clearance: float = 1.5
    """Least distance in m between the start point and any mover's initial position."""
    control_period: float | None = None
    """Seconds per env step, a whole number of physics timesteps; None takes the action mode's default
    (``DEFAULT_PERIODS``: 0.4 s for a discrete move, 0.2 s for a continuous velocity command). See
    ``period`` for the resolved value."""
    move_share: float = 0.8
    """Discrete and waypoint modes: share of the step in which the minimum-jerk move to the target is flown;
    the rest of the step holds the target (it settles the servo lag)."""
    position_gain: float = 5.0
    """Discrete and waypoint modes: proportional correction toward the reference position, in 1/s, added to the
    reference velocity (see ``actions.DiscreteMoves.control``)."""
    command_speed: float | None = None
    """Continuous mode: the velocity in m/s per axis that an action component of 1 commands; None takes the
    UAV's ``max_speed`` (4 m/s). The paper maps u in [-1, 1]^3 to velocity commands without giving the
    scale; 2.5 m/s moves the UAV at most one voxel (0.5 m) per axis in a 0.2 s step, as Eq. 1 does."""
    observe_velocity: bool = False
    """Add ``obs["velocity"]``, the UAV's velocity in m/s (off: the paper's observation)."""
    observe_offset: bool = False
    """Add ``obs["offset"]``, the UAV's position inside the map's centre voxel, (p - voxel centre) / voxel
    size in [-0.5, 0.5]^3. The map is aligned to the world lattice, so between voxel centres (the continuous
    mode) it alone cannot tell a UAV grazing a wall from one a quarter voxel away (off: the paper's)."""
    max_episode_steps: int = 100
    """Time limit applied by TimeLimit on registered ids (truncation)."""
    reuse_model: bool = True
    """Compile the scene once per env and re-pose its obstacles at every reset (``scene_reuse``); False
    compiles a new model at every reset, the slower reference path (the episodes are the same)."""
    render_width: int = 640
    render_height: int = 480
    render_camera: str = "uav_chase"
    """Camera for render(): 'uav_chase', 'uav_fpv' or 'overview'."""

    def __post_init__(self) -> None:
        owner = "EnvConfig"
        for name, kind in (("scene", SceneConfig), ("map", MapConfig), ("reward", RewardConfig)):
            if not isinstance(getattr(self, name), kind):
                fail(owner, name, getattr(self, name), f"must be a {kind.__name__}")
        check_choice(owner, "action_mode", self.action_mode, MODE_NAMES)
        check_choice(owner, "waypoint_origin", self.waypoint_origin, WAYPOINT_ORIGINS)
        for name in ("target_distance", "goal_epsilon", "position_gain"):
            check_positive(owner, name, getattr(self, name))
        for name in ("distance_tolerance", "spawn_clearance", "mover_clearance"):
            check_non_negative(owner, name, getattr(self, name))
        if self.control_period is not None:
            check_positive(owner, "control_period", self.control_period)
            if self.control_period > MAX_CONTROL_PERIOD:
                fail(owner, "control_period", self.control_period, f"must be <= {MAX_CONTROL_PERIOD:g} s")
        if (
            isinstance(self.move_share, bool)
            or not isinstance(self.move_share, (int, float))
            or not 0.0 < self.move_share <= 1.0
        ):
            fail(owner, "move_share", self.move_share, "must be a number in (0, 1]")
        if self.command_speed is not None:
            check_positive(owner, "command_speed", self.command_speed)
            if self.command_speed > self.scene.uav.max_speed:
                fail(
                    owner,
                    "command_speed",
                    self.command_speed,
                    f"must be <= the UAV's max_speed={self.scene.uav.max_speed:g} m/s (its actuators' range)",
                )
        for name in ("observe_velocity", "observe_offset", "reuse_model", "waypoint_snap"):
            if not isinstance(getattr(self, name), bool):
                fail(owner, name, getattr(self, name), "must be True or False")
        if self.reward.clearance and self.clearance_margin <= 0:
            fail(
                owner,
                "reward",
                self.reward,
                f"clearance={self.reward.clearance:g} needs SceneConfig.uav.collision_radius="
                f"{self.scene.uav.collision_radius:g} m below half a voxel ({self.scene.voxel_size / 2:g} m)",
            )
        if self.waypoint_snap and self.waypoint_origin != "voxel":
            fail(owner, "waypoint_snap", True, "needs waypoint_origin='voxel' (moves snap to voxel centres)")
        substeps = self.period / self.scene.timestep
        if abs(substeps - round(substeps)) > 1e-6 or round(substeps) < 1:
            fail(
                owner,
                "control_period",
                self.control_period,
                f"must be a whole multiple of SceneConfig.timestep={self.scene.timestep:g} s "
                f"(None takes {DEFAULT_PERIODS[self.action_mode]:g} s for the {self.action_mode} mode)",
            )
        if round(substeps) > MAX_SUBSTEPS:
            fail(
                owner,
                "control_period",
                self.control_period,
                f"needs {round(substeps)} physics steps of {self.scene.timestep:g} s; at most {MAX_SUBSTEPS} "
                f"are allowed per env step: raise SceneConfig.timestep or shorten the period",
            )
        sx, sy, sz = self.scene.arena_size
        reach = (sx**2 + sy**2 + sz**2) ** 0.5 - 2 * (self.spawn_clearance + self.scene.voxel_size)
        if self.target_distance > reach:
            fail(
                owner,
                "target_distance",
                self.target_distance,
                f"must be <= {reach:.2f} m to fit in a {sx:g} x {sy:g} x {sz:g} m arena with the spawn clearance",
            )
        if self.goal_epsilon >= self.target_distance:
            fail(owner, "goal_epsilon", self.goal_epsilon, "must be smaller than target_distance")
        check_int_range(owner, "max_episode_steps", self.max_episode_steps, 1)
        check_int_range(owner, "render_width", self.render_width, 16, 4096)
        check_int_range(owner, "render_height", self.render_height, 16, 4096)
        check_choice(owner, "render_camera", self.render_camera, ("uav_chase", "uav_fpv", "overview"))

    @property
    def period(self) -> float:
        """Seconds per env step: ``control_period``, or the action mode's default when it is None."""
        return DEFAULT_PERIODS[self.action_mode] if self.control_period is None else float(self.control_period)

    @property
    def velocity_limits(self) -> VelocityLimits:
        """The UAV and step figures the velocity-command shield predicts a flight with."""
        uav = self.scene.uav
        return VelocityLimits(
            voxel=self.scene.voxel_size,
            radius=uav.collision_radius,
            speed=self.speed_scale,
            period=self.period,
            max_acceleration=uav.max_acceleration,
            time_constant=uav.mass / uav.velocity_gain,
            timestep=self.scene.timestep,
        )

    @property
    def clearance_margin(self) -> float:
        """The clearance reward term's margin in m: the gap a UAV at its voxel's centre keeps to a face
        neighbour (half a voxel minus the collision radius)."""
        return self.scene.voxel_size / 2 - self.scene.uav.collision_radius

    @property
    def speed_scale(self) -> float:
        """Continuous mode: m/s per unit of action (``command_speed`` or the UAV's max_speed)."""
        return self.scene.uav.max_speed if self.command_speed is None else float(self.command_speed)

    @property
    def action_reach(self) -> float:
        """Box modes: metres per axis that an action component of 1 moves the UAV in one step."""
        if self.action_mode == "waypoint":
            return float(self.scene.voxel_size)
        return self.speed_scale * self.period

    @property
    def substeps(self) -> int:
        return int(round(self.period / self.scene.timestep))

    @property
    def move_time(self) -> float:
        """Duration of a discrete move's trajectory in s (the rest of the step holds the target)."""
        return self.move_share * self.period


@dataclass(frozen=True)
class Permutation:
    """One row of the paper's Table III (one agent each)."""

    name: str
    kind: str
    target_distance: float
    n_movers: int
    max_episode_steps: int


PERMUTATIONS = {
    "perm1": Permutation("perm1", "empty", 4.0, 0, 100),
    "perm2": Permutation("perm2", "static", 4.0, 0, 100),
    "perm3": Permutation("perm3", "static", 4.0, 4, 100),
    "perm4": Permutation("perm4", "static", 4.0, 10, 100),
    "perm5": Permutation("perm5", "static", 7.0, 4, 150),
    "perm6": Permutation("perm6", "static", 7.0, 10, 150),
    # Phase 3 of the curriculum: floating obstacles and tunnels.
    "complex": Permutation("complex", "complex", 7.0, 4, 150),
}


def permutation_config(name: str, algorithm: str | None = None, **overrides) -> EnvConfig:
    """The EnvConfig of a Table III permutation ('perm1'..'perm6' or 'complex'), with field overrides.

    ``algorithm`` ('ppo', 'dqn' or 'ddpg'; default 'ppo') sets the paper's env of that algorithm: its
    Table I reward and its action mode (``actions.ALGORITHM_ACTION_MODES``); an explicit ``reward`` or
    ``action_mode`` wins over it. ``reward`` may be a Table I reward name or a RewardConfig. A ``scene``
    given here is used as it is; otherwise the permutation's scene kind and mover count are applied to
    SceneConfig(). (``preset=`` is the older name of ``algorithm=``.)
    """
    check_choice("permutation", "name", name, PERMUTATIONS)
    algorithm = algorithm_argument(algorithm, overrides)
    reward_name = algorithm or "ppo"
    overrides.setdefault("action_mode", paper_action_mode(reward_name))
    perm = PERMUTATIONS[name]
    scene = overrides.pop("scene", None) or replace(SceneConfig(), kind=perm.kind, n_movers=perm.n_movers)
    overrides = env_overrides({"reward": reward_name, **overrides}, "permutation_config")
    base: dict[str, Any] = dict(
        scene=scene, target_distance=perm.target_distance, max_episode_steps=perm.max_episode_steps
    )
    base.update(overrides)
    return EnvConfig(**base)


def constructor_config(
    config: EnvConfig | None, permutation: str | None, algorithm: str | None, overrides: dict, where: str
) -> EnvConfig:
    """The EnvConfig an env constructor was given: ``config`` itself (with ``overrides``), or the one of
    ``permutation`` (default perm1) and ``algorithm`` with ``overrides``; not both (``preset=`` accepted for
    ``algorithm=``)."""
    algorithm = algorithm_argument(algorithm, overrides)
    if config is not None and (permutation is not None or algorithm is not None):
        raise ValueError("give either config or permutation/algorithm, not both")
    if config is None:
        return permutation_config(permutation or "perm1", algorithm, **overrides)
    return replace(config, **env_overrides(overrides, where)) if overrides else config


def algorithm_argument(algorithm: str | None, overrides: dict) -> str | None:
    """The ``algorithm=`` of an env constructor, taking the older keyword ``preset=`` from ``overrides``
    (with a DeprecationWarning); checked against the algorithms."""
    if "preset" in overrides:
        older = overrides.pop("preset")
        warnings.warn("the env keyword preset= is now algorithm=", DeprecationWarning, stacklevel=3)
        if algorithm is not None and older is not None and older != algorithm:
            raise ValueError(f"give algorithm={algorithm!r} or preset={older!r} (its older name), not both")
        algorithm = algorithm or older
    return None if algorithm is None else check_algorithm(algorithm)


def env_overrides(overrides: dict, where: str) -> dict:
    """EnvConfig field overrides as given to an env constructor, checked: unknown fields raise (listing
    the valid ones) and a ``reward`` given by name becomes its Table I RewardConfig."""
    unknown = sorted(set(overrides) - set(EnvConfig.__dataclass_fields__))
    if unknown:
        fail(
            where, "overrides", unknown, f"unknown EnvConfig fields; valid are {sorted(EnvConfig.__dataclass_fields__)}"
        )
    if isinstance(overrides.get("reward"), str):
        overrides = {**overrides, "reward": RewardConfig.table_i(overrides["reward"])}
    return overrides
