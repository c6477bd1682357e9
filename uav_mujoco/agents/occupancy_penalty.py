"""A known-rule term in DDPG's actor loss: the share of its move aimed at voxels its map marks occupied.

Not in the paper. Measured on the DDPG policy trained without it (the `revisited`-channel recipe's seed 0,
unseen seeds 5,000,000 + i, moves snapped to voxel centres): 8 of its 12 perm-2 static collisions and 16
of 18 in perm 6 were moves whose target voxel its own map marked occupied, though the 27 voxels around
the UAV reach its heads as raw bits. The actor learns only through the critic's gradient, and a critic
that has seen few collisions is smooth where the true value drops off a cliff.

In the waypoint mode with the voxel origin, a saturated action component moves one voxel along its axis;
``occupied_share`` spreads an action u over the 27 neighbour moves with trilinear weights (per axis
max(0, -u), 1 - |u|, max(0, u) for the moves -1, 0, +1; weight 1 on the lattice point a snapped move
rounds to when u lies on it) and sums the weights of the occupied ones. For continuous velocity commands
(with ``observe_offset``, so that the actor knows where in its voxel it is) the point spread is where the
command would end the step if flown at its speed from the UAV's offset, ``move_end``: offset + u times the
voxels one action unit moves in a step (``EnvConfig.action_reach`` / voxel); a point off the voxel centre
toward an occupied neighbour then weighs on it, which is the grazing a continuous UAV does. ``DDPGTwoRates`` subtracts
``occupancy_penalty`` times it from the critic's value in the actor loss only, so the critic still learns
the environment's returns and the actor is pushed, with a direct gradient, off moves into walls.

``sphere_contact`` is the other shape for velocity commands (``hyperparameters.occupancy_sphere`` > 0):
instead of the end point's trilinear weight, how deep a sphere of that radius around the points the
command passes (half way and at the step's end) reaches into the voxels the map marks occupied, 0 where
it keeps clear of them. The share costs every command that ends off centre toward a wall; the sphere
costs only those that bring the UAV's body near one, which is where it grazes.

``servo_end`` (``hyperparameters.occupancy_servo`` = 1) is the end point as the UAV flies it: its velocity
servo starts from the observed velocity and its force limit (30 m/s^2 in the default UAV) takes most of a
0.2 s step to reverse 2.5 m/s, so a command away from a wall still ends up to a fifth of a voxel nearer
to it than offset + u says. It steps the servo as ``env.shield.flown_points`` does, in torch.
"""

from __future__ import annotations

import torch as th

from uav_mujoco.agents.collision_replay import occupied_neighbours

NEIGHBOUR_OFFSETS = th.stack(
    th.meshgrid(th.arange(-1.0, 2.0), th.arange(-1.0, 2.0), th.arange(-1.0, 2.0), indexing="ij"), dim=-1
).reshape(27, 3)
"""(27, 3): the neighbour voxels' offsets in the order of ``occupied_neighbours``."""
PATH_FRACTIONS = (0.5, 1.0)
"""Where along a command's step ``sphere_contact`` is read (the flight bends little within one step)."""


def axis_weights(u: th.Tensor) -> th.Tensor:
    """(B, 3, 3): for each of an action's three components, its weights on the moves -1, 0, +1."""
    return th.stack([th.relu(-u), 1.0 - u.abs(), th.relu(u)], dim=-1)


def occupied_share(maps: th.Tensor, actions: th.Tensor, channel: int) -> th.Tensor:
    """(B,) in [0, 1]: trilinear weight of ``actions`` (B, 3) in [-1, 1] on occupied neighbour voxels of
    ``maps`` (B, C, n, n, n), channel ``channel`` (the UAV's own voxel never counts)."""
    occupied = occupied_neighbours(maps, channel).reshape(-1, 3, 3, 3).to(actions.dtype)
    w = axis_weights(actions.clamp(-1.0, 1.0))
    return th.einsum("bi,bj,bk,bijk->b", w[:, 0], w[:, 1], w[:, 2], occupied)


def move_end(observations: dict[str, th.Tensor], actions: th.Tensor, reach: float) -> th.Tensor:
    """(B, 3) in [-1, 1]: where a move ends relative to the UAV's voxel centre, in voxels: the action itself
    for waypoints from the voxel centre (``reach`` 0), otherwise the observed offset plus ``reach`` voxels
    per action unit (continuous velocity commands), clamped to the 27 voxels around the UAV."""
    if reach == 0.0:
        return actions
    return (observations["offset"].to(actions.dtype) + reach * actions).clamp(-1.0, 1.0)


def sphere_contact(maps: th.Tensor, points: th.Tensor, channel: int, radius: float) -> th.Tensor:
    """(B,) >= 0: for ``points`` (B, 3) in voxels from the UAV's voxel centre, the sum over the occupied
    neighbour voxels of ``maps`` of 1 - d / ``radius`` (voxels), where d < ``radius`` is the distance from
    the point to that voxel's box: 0 while a sphere of that radius keeps clear of them."""
    occupied = occupied_neighbours(maps, channel).to(points.dtype)
    boxes = NEIGHBOUR_OFFSETS.to(points)
    outside = th.relu((points.clamp(-1.5, 1.5).unsqueeze(1) - boxes).abs() - 0.5)
    distance = th.sqrt((outside * outside).sum(dim=-1) + 1e-12)
    return (th.relu(1.0 - distance / radius) * occupied).sum(dim=1)


def path_contact(
    observations: dict[str, th.Tensor], actions: th.Tensor, reach: float, channel: int, radius: float
) -> th.Tensor:
    """(B,): the largest ``sphere_contact`` of a velocity command's points along its step (``PATH_FRACTIONS``
    of ``reach`` voxels per action unit from the observed offset)."""
    offset = observations["offset"].to(actions.dtype)
    maps = observations["map"]
    return th.stack(
        [sphere_contact(maps, offset + f * reach * actions, channel, radius) for f in PATH_FRACTIONS], dim=0
    ).amax(dim=0)


def servo_end(observations: dict[str, th.Tensor], actions: th.Tensor, limits: dict[str, float]) -> th.Tensor:
    """(B, 3) in [-1, 1]: where a velocity command ends the step in voxels from the UAV's voxel centre, its
    velocity servo stepped from the observed velocity (``observations["velocity"]``, m/s) as the physics
    integrator does (``env.shield.flown_points``; ``limits``: the fields of ``env.shield.VelocityLimits``)."""
    h, g = limits["timestep"], 1.0 / limits["time_constant"]
    step_change = limits["max_acceleration"] * h
    v = observations["velocity"].to(actions.dtype)
    target = actions * limits["speed"]
    p = th.zeros_like(actions)
    for _ in range(max(int(round(limits["period"] / h)), 1)):
        tracked = (v + h * g * target) / (1.0 + h * g)
        v = v + (tracked - v).clamp(-step_change, step_change)
        p = p + v * h
    return (observations["offset"].to(actions.dtype) + p / limits["voxel"]).clamp(-1.0, 1.0)
