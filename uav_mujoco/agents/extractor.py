"""The Conv3d features extractor shared by PPO, DQN and DDPG.

The voxel map (C, n, n, n) goes through a 3x3x3 "patch" convolution with stride 3 (15 -> 5 voxels per
side: each 1.5 m block of the map becomes 16 learned features), a 3x3x3 stride-2 convolution (5 -> 3,
32 channels, zero-padded) and a linear layer; the goal vector g through a two-layer MLP fed with g / ``goal_scale``,
its direction g / |g| and its length |g| / ``goal_scale``; the two are concatenated. On a CPU the cost of
an update is set by the voxels times the channels of the first layers, so the first layer does not
overlap its windows (the alternatives' costs: ``benchmarks/bench_extractor.py``, ``docs/benchmarks.md``).

``conv2_padding=0`` (preset ``[policy] conv2_padding = 0``; not the default, which the committed policies
use) drops the second layer's zero padding: 5 -> 2 per side, windows over blocks 0-2 and 2-4, which still
cover the whole map. The layer then computes 8 positions instead of 27 and the linear layer reads 256
features instead of 864: a cheaper update for the same inputs.

The patch convolution folds the UAV's whole neighbourhood into one patch, which hides what matters most
for not flying into a wall, so the 27 voxels around the UAV (the centre 3x3x3 block, every channel) also
go to the heads as raw bits (``neighbours=True``): a move into an occupied voxel is then one weight away
from its consequence. Behaviour cloning of the A* follower on permutation 2 reached 0.79 success without
them and 0.87 with them (one seed each).

Where the observation holds the UAV's velocity (``EnvConfig.observe_velocity``) or its offset inside
the centre voxel (``EnvConfig.observe_offset``), they join the goal MLP's input: the velocity scaled by
the UAV's top speed (half the space's bound), the offset as it is (in voxels).
"""

from __future__ import annotations

import gymnasium as gym
import torch
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from torch import nn

from uav_mujoco.agents.hyperparameters import DEFAULT_CONV2_PADDING


def _conv_out(n: int, kernel: int, stride: int, padding: int) -> int:
    return (n + 2 * padding - kernel) // stride + 1


class VoxelExtractor(BaseFeaturesExtractor):
    """Dict(map=(C, n, n, n) uint8, goal=(3,)) -> features (map_features + goal_features,)."""

    velocity_scale: torch.Tensor  # a buffer, present when the observation holds the velocity

    def __init__(
        self,
        observation_space: gym.spaces.Dict,
        channels: tuple[int, int] = (16, 32),
        patch: int = 3,
        map_features: int = 128,
        goal_features: int = 64,
        goal_scale: float = 5.0,
        neighbours: bool = True,
        conv2_padding: int = DEFAULT_CONV2_PADDING,
    ):
        map_space = observation_space["map"]
        assert isinstance(map_space, gym.spaces.Box)
        in_channels, n = map_space.shape[0], map_space.shape[1]
        extra = 27 * in_channels if neighbours else 0
        super().__init__(observation_space, features_dim=map_features + goal_features + extra)
        self.neighbours = neighbours
        self._centre = n // 2
        c1, c2 = channels
        side = _conv_out(_conv_out(n, patch, patch, 0), 3, 2, conv2_padding)
        self.map_net = nn.Sequential(
            nn.Conv3d(in_channels, c1, kernel_size=patch, stride=patch),
            nn.ReLU(),
            nn.Conv3d(c1, c2, kernel_size=3, stride=2, padding=conv2_padding),
            nn.ReLU(),
            nn.Flatten(),
            nn.Linear(c2 * side**3, map_features),
            nn.ReLU(),
        )
        # the goal enters as (g / scale, g / |g|, |g| / scale): the direction is what the action depends on
        velocity = observation_space.spaces.get("velocity")
        self.with_velocity = isinstance(velocity, gym.spaces.Box)
        if isinstance(velocity, gym.spaces.Box):
            speed = torch.as_tensor(velocity.high, dtype=torch.float32) / 2.0
            self.register_buffer("velocity_scale", speed.clamp_min(1e-6))
        self.with_offset = "offset" in observation_space.spaces
        inputs = sum(width for _, width in self.vector_inputs(observation_space))
        self.goal_net = nn.Sequential(
            nn.Linear(inputs, goal_features), nn.ReLU(), nn.Linear(goal_features, goal_features), nn.ReLU()
        )
        self.goal_scale = goal_scale

    @staticmethod
    def vector_inputs(observation_space: gym.spaces.Dict) -> list[tuple[str, int]]:
        """The goal MLP's inputs in ``forward``'s order, as (observation key, columns): the goal's 7
        (g / scale, g / |g|, |g| / scale), then the velocity's and the offset's 3 where the observation holds them."""
        spaces = observation_space.spaces
        return [("goal", 7)] + [(key, 3) for key in ("velocity", "offset") if key in spaces]

    @classmethod
    def vector_slices(cls, observation_space: gym.spaces.Dict) -> list[tuple[str, slice]]:
        """Each of ``vector_inputs`` with the columns of the goal MLP's first layer that it feeds."""
        slices, start = [], 0
        for key, width in cls.vector_inputs(observation_space):
            slices.append((key, slice(start, start + width)))
            start += width
        return slices

    def forward(self, observations: dict[str, torch.Tensor]) -> torch.Tensor:
        voxels = observations["map"].float()
        goal = observations["goal"].float()
        norm = goal.norm(dim=1, keepdim=True)
        inputs = [goal / self.goal_scale, goal / norm.clamp_min(1e-6), norm / self.goal_scale]
        if self.with_velocity:
            inputs.append(observations["velocity"].float() / self.velocity_scale)
        if self.with_offset:
            inputs.append(observations["offset"].float())
        goal_in = torch.cat(inputs, dim=1)
        parts = [self.map_net(voxels), self.goal_net(goal_in)]
        if self.neighbours:
            c = self._centre
            parts.append(voxels[:, :, c - 1 : c + 2, c - 1 : c + 2, c - 1 : c + 2].flatten(1))
        return torch.cat(parts, dim=1)
