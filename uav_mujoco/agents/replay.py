"""A replay buffer that hands the learner float maps, converted once per sampled batch.

SB3's ``DictReplayBuffer`` stores the uint8 voxel map as it comes (a 100k buffer of 2-channel 15^3 maps
takes 1.35 GB that way, 5.4 GB as float32) and samples it as uint8 tensors; every features-extractor pass
then converts the batch to float again (``preprocess_obs``), five times per DDPG/TD3 gradient step
(actor and critic on the observations, their targets on the next ones, the critic again in the actor
loss). Sampling the map as float32 once makes those passes no-ops; the values are the same (uint8 to
float32 is exact), so training is unchanged.
"""

from __future__ import annotations

import numpy as np
import torch as th
from stable_baselines3.common.buffers import DictReplayBuffer


class FloatMapReplayBuffer(DictReplayBuffer):
    """``DictReplayBuffer`` whose sampled uint8 observation arrays come back as float32 tensors."""

    def to_torch(self, array: np.ndarray, copy: bool = True) -> th.Tensor:
        if array.dtype == np.uint8:
            # the sampled array is a fresh fancy-indexed copy: one conversion, no second copy
            return th.from_numpy(array).to(device=self.device, dtype=th.float32)
        return super().to_torch(array, copy)
