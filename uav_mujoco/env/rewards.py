"""Reward of Eq. 2, R = R_goal + R_collision + R_dist + R_time + R_step, as small unscaled terms.

Each term returns an unscaled value; ``RewardConfig`` holds the scales (with their signs). The presets
hold exactly the paper's Table I values. Four terms are not in the paper (scale 0 in every preset):
``revisit``, a cost for ending a step in a voxel the UAV has already been in, which makes a loop between
voxels cost more than the living penalty alone, and ``proximity``, a cost per voxel around the UAV that a
mover or another UAV occupies after the step, which pays for the distance kept to what moves, and
``clearance``, a cost for ending a step closer to a voxel the map shows statically occupied than a UAV at
its voxel's centre is to a face neighbour, which pays for the distance kept to walls between voxel centres
(the continuous mode's UAV is anywhere in its voxel), and ``idle``, the shortfall of the command from a
one-voxel move (1 for hover), which at the movement cost's scale makes hovering cost what a straight move
costs, so that a larger movement cost prices the length of a path without making hovering the cheap way
out of a detour.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import TYPE_CHECKING

import numpy as np

from uav_mujoco.errors import check_choice, fail

if TYPE_CHECKING:
    from uav_mujoco.env.config import EnvConfig
    from uav_mujoco.env.sensor import VoxelSensor

TERMS = ("goal", "collision", "dist", "time", "step", "revisit", "proximity", "clearance", "idle")


def goal_term(reached: bool) -> float:
    """1 when the UAV is within epsilon of the goal (the sparse goal reward)."""
    return 1.0 if reached else 0.0


def collision_term(collided: bool) -> float:
    """1 on a collision with a static obstacle or a mover (the episode then ends)."""
    return 1.0 if collided else 0.0


def dist_term(previous_distance: float, distance: float) -> float:
    """Reduction of the Euclidean goal distance in metres over the step (negative when moving away)."""
    return previous_distance - distance


def time_term() -> float:
    """1 per step: the living penalty's unit."""
    return 1.0


def step_term(command: np.ndarray) -> float:
    """Norm of the normalised velocity command (0 for hover): the movement cost's unit."""
    return float(np.linalg.norm(command))


def idle_term(command: np.ndarray) -> float:
    """1 - |u| for a normalised command shorter than one voxel's straight move, 0 otherwise: 1 for hover, 0 for
    every move of Eq. 1. With ``idle`` and ``step`` at the same scale a step costs scale x max(|u|, 1): hovering
    as much as a straight move, a diagonal more (not in the paper)."""
    return max(0.0, 1.0 - float(np.linalg.norm(command)))


def revisit_term(revisited: bool) -> float:
    """1 when the step ends in a lattice voxel the UAV was in at the reset or after an earlier step
    (staying in its voxel counts): the loop cost's unit (not in the paper)."""
    return 1.0 if revisited else 0.0


def proximity_term(near: int) -> float:
    """How many of the 26 voxels around the UAV's voxel a mover or another UAV occupies after the step
    (``VoxelSensor.dynamic_neighbours``): the unit of the cost of flying close to what moves (not in the
    paper)."""
    return float(near)


def clearance_term(gap: float, margin: float) -> float:
    """How far the UAV's surface is inside ``margin`` of the nearest statically occupied voxel, as a share
    of it: 0 at a gap of ``margin`` or more, 1 touching. ``gap`` is the distance in m from the UAV's sphere
    to the nearest occupied voxel box of the 27 around it (``VoxelSensor.static_distance`` minus the
    collision radius), ``margin`` the gap a UAV at its voxel's centre keeps to a face neighbour (half a
    voxel minus the radius): flights through voxel centres cost nothing (not in the paper)."""
    return float(min(max(1.0 - gap / margin, 0.0), 1.0))


def clearance_gap(config: EnvConfig, sensor: VoxelSensor, position) -> float:
    """``clearance_term``'s gap for a UAV at ``position``: from its collision sphere to the nearest voxel the
    map shows statically occupied, in m (inf when none of the 27 around it is)."""
    return sensor.static_distance(position) - config.scene.uav.collision_radius


def step_terms(
    success: bool,
    collided: bool,
    previous_distance: float,
    distance: float,
    command: np.ndarray,
    revisited: bool,
    near: int = 0,
    gap: float = math.inf,
    margin: float = 1.0,
) -> dict[str, float]:
    """Every unscaled term of one step, keyed by ``TERMS`` (``gap`` and ``margin``: ``clearance_term``'s)."""
    return {
        "goal": goal_term(success),
        "collision": collision_term(collided),
        "dist": dist_term(previous_distance, distance),
        "time": time_term(),
        "step": step_term(command),
        "revisit": revisit_term(revisited),
        "proximity": proximity_term(near),
        "clearance": clearance_term(gap, margin),
        "idle": idle_term(command),
    }


@dataclass(frozen=True)
class RewardConfig:
    """Scales of the Eq. 2 terms; the sign is in the scale (collision, time, step, revisit, proximity,
    clearance and idle are penalties)."""

    goal: float = 10.0
    collision: float = -10.0
    dist: float = 0.1
    time: float = 0.0
    step: float = -0.001
    revisit: float = 0.0
    proximity: float = 0.0
    clearance: float = 0.0
    idle: float = 0.0

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if not isinstance(value, (int, float)) or not np.isfinite(value):
                fail("RewardConfig", f.name, value, "must be a finite number")

    @classmethod
    def table_i(cls, name: str) -> "RewardConfig":
        """Table I's reward of algorithm ``name`` ('dqn', 'ddpg' or 'ppo')."""
        check_choice("RewardConfig", "reward", name, TABLE_I_REWARDS)
        return TABLE_I_REWARDS[name]

    preset = table_i  # its older name

    def combine(self, terms: dict[str, float]) -> tuple[float, dict[str, float]]:
        """Scaled terms keyed ``reward_<term>`` and their sum."""
        scaled = {f"reward_{name}": getattr(self, name) * terms[name] for name in TERMS}
        return float(sum(scaled.values())), scaled


TABLE_I_REWARDS = {  # Table I of the paper: the reward scales of each algorithm
    "dqn": RewardConfig(goal=100.0, collision=-30.0, dist=4.0, time=-0.05, step=-0.001),
    "ddpg": RewardConfig(goal=100.0, collision=-30.0, dist=4.0, time=0.0, step=-0.001),
    "ppo": RewardConfig(goal=10.0, collision=-10.0, dist=0.1, time=0.0, step=-0.001),
}
REWARD_PRESETS = TABLE_I_REWARDS  # its older name
