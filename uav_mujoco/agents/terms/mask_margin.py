"""A known-rule term in DQN's loss: the moves the shield would mask held below the best allowed move.

Not in the paper. With the shield (``env.shield.safe_moves``: no move whose voxels, the target and for a
diagonal the edge and corner voxels it passes beside, the UAV's own map shows occupied) the rehearsal DQN
(``dqn_rehearsal``, the committed DQN before this term) reaches 0.88 / 0.95 of the perm-6 / complex test
goals against 0.81 / 0.88 without: most of its failures are
moves into voxels its map shows occupied, although the 27 voxels around the UAV reach its Q-network as
raw bits. A move into a wall is learned only from the few collisions the replay holds, and collision
replay (``collision_replay.py``), which supplies more, froze the DQN into stuck timeouts.

This term states the rule as a large-margin loss, as DQfD does for demonstrated actions: each replayed
observation with a masked move pays ``relu(max_masked Q(s) - max_allowed Q(s) + margin)``, the best
allowed move's value held fixed (no gradient). It is 0 once the best masked move is ``margin`` reward units
below the best allowed one, so the allowed moves' values are left to the TD loss and the greedy move is
the one the masked arg-max would take. Its batch mean is added to the Huber TD loss (``q_loss``).

Only the best masked move of each observation is pushed: a first form summed the hinge over every masked
move (up to 19 beside a wall, each with the TD loss's gradient weight) with a margin of 2 and, continued
from the rehearsal DQN on the perm 2-6 mixture, left it hovering (trainer evaluation after 10k steps:
0.07 success, 0.85 timeouts). The rehearsal DQN's Q-values are about 110 with a median gap of 0.17
between its two best moves, so a margin of a few tenths already decides the arg-max.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
import torch as th
import torch.nn.functional as F

from uav_mujoco.agents.terms.base import TrainingTerm, hyperparameter, require_known_voxels
from uav_mujoco.agents.terms.collision_replay import occupied_neighbours
from uav_mujoco.env.actions import DIRECTIONS, HOVER, direction_index
from uav_mujoco.env.shield import MOVE_BOXES

if TYPE_CHECKING:
    from uav_mujoco.agents.preset import AgentPreset


def _box_matrix() -> th.Tensor:
    """(27, 27): entry [a, k] is 1 where neighbour voxel k (in the moves' order) lies in move a's box."""
    boxes = np.zeros((len(DIRECTIONS), len(DIRECTIONS)), dtype=np.float32)
    for a, box in enumerate(MOVE_BOXES):
        if a != HOVER:
            for offset in box:
                boxes[a, direction_index(offset)] = 1.0
    return th.as_tensor(boxes)


MOVE_BOX_MATRIX = _box_matrix()


def masked_moves(maps: th.Tensor, channel: int) -> th.Tensor:
    """(B, 27) bool: the moves ``shield.safe_moves`` refuses for each map of ``maps`` (B, C, n, n, n), read
    from channel ``channel`` (occupancy); hover is never masked."""
    occupied = occupied_neighbours(maps, channel).to(MOVE_BOX_MATRIX.dtype)
    return occupied @ MOVE_BOX_MATRIX.to(maps.device).T > 0.5


def margin_loss(q_values: th.Tensor, masked: th.Tensor, margin: float) -> th.Tensor:
    """Scalar >= 0: the batch mean of ``relu(max_masked Q(s) - max_allowed Q(s) + margin)``, the allowed
    maximum detached (0 for an observation with no masked move): only the best masked move of each
    observation is pushed, and only until the greedy move is an allowed one by ``margin``."""
    allowed_best = q_values.masked_fill(masked, -th.inf).amax(dim=1).detach()
    masked_best = q_values.masked_fill(~masked, -th.inf).amax(dim=1)
    excess = F.relu(masked_best - allowed_best + margin)
    return th.where(masked.any(dim=1), excess, th.zeros_like(excess)).mean()


FIELDS = ("mask_margin",)
"""Its setting: ``hyperparameters.mask_margin`` (DQN; 0: off)."""


class MaskMargin(TrainingTerm):
    """The margin loss on each replayed batch, the mask read from map channel ``channel``."""

    name = "mask_margin"

    def __init__(self, margin: float, channel: int):
        self.margin, self.channel = float(margin), int(channel)

    def q_loss(self, model: Any, q_values: th.Tensor, batch: Any) -> th.Tensor:
        return margin_loss(q_values, masked_moves(batch.observations["map"], self.channel), self.margin)


def check(preset: AgentPreset) -> None:
    value = hyperparameter(preset, "mask_margin")
    if value > 0.0:
        require_known_voxels(preset, f"hyperparameters.mask_margin={value}", discrete=True)


def term(preset: AgentPreset) -> MaskMargin | None:
    value = hyperparameter(preset, "mask_margin")
    return MaskMargin(value, preset.occupancy_channel) if value > 0.0 else None
