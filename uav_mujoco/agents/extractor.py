"""The Conv3d features extractor shared by PPO, DQN and DDPG.

The voxel map (C, n, n, n) goes through two stride-2 3x3x3 convolutions (15 -> 8 -> 4 voxels per side)
and a linear layer; the goal vector, divided by ``goal_scale`` metres, through a small MLP; the two are
concatenated. The first layer is strided because on a CPU the cost of an update is set by the voxels
times the channels of the first layers: a stride-1 first layer on the full 15^3 grid is about 20x the
multiply-adds of this design (see benchmarks/bench_extractor.py and the README for what was measured).
"""
from __future__ import annotations

import gymnasium as gym
import torch
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from torch import nn


def _conv_out(n: int) -> int:
    return (n + 2 - 3) // 2 + 1


class VoxelExtractor(BaseFeaturesExtractor):
    """Dict(map=(C, n, n, n) uint8, goal=(3,)) -> features (map_features + goal_features,)."""

    def __init__(self, observation_space: gym.spaces.Dict, channels: tuple[int, int] = (8, 16),
                 map_features: int = 128, goal_features: int = 32, goal_scale: float = 5.0):
        map_space = observation_space["map"]
        in_channels, n = map_space.shape[0], map_space.shape[1]
        super().__init__(observation_space, features_dim=map_features + goal_features)
        c1, c2 = channels
        side = _conv_out(_conv_out(n))
        self.map_net = nn.Sequential(
            nn.Conv3d(in_channels, c1, kernel_size=3, stride=2, padding=1), nn.ReLU(),
            nn.Conv3d(c1, c2, kernel_size=3, stride=2, padding=1), nn.ReLU(),
            nn.Flatten(),
            nn.Linear(c2 * side ** 3, map_features), nn.ReLU(),
        )
        self.goal_net = nn.Sequential(nn.Linear(observation_space["goal"].shape[0], goal_features), nn.ReLU())
        self.goal_scale = goal_scale

    def forward(self, observations: dict[str, torch.Tensor]) -> torch.Tensor:
        voxels = observations["map"].float()
        goal = observations["goal"].float() / self.goal_scale
        return torch.cat([self.map_net(voxels), self.goal_net(goal)], dim=1)
