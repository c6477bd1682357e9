"""The safety shield applied to a trained policy (``env.shield``): the policy's own preference, restricted
to the moves the UAV's map shows free.

- discrete mode (DQN, PPO): the arg-max of the Q-values (DQN) or the action logits (PPO) over the allowed
  moves;
- snapped waypoints (the committed DDPG): the allowed move nearest to the actor's action;
- velocity commands (the committed DDPG): ``shield.safe_velocity``, the command nearest to the actor's whose
  predicted flight keeps the UAV's sphere clear of the voxels its map shows occupied;
- unsnapped waypoints: ``shield.filter_velocity`` on the actor's action.
"""

from __future__ import annotations

from typing import Any, Callable

import numpy as np
import torch as th

from uav_mujoco.env.actions import CONTINUOUS, DIRECTIONS, DISCRETE
from uav_mujoco.env.shield import filter_velocity, masked_argmax, nearest_safe_move, safe_velocity


def shielded_velocity(nav: Any, action: np.ndarray) -> np.ndarray:
    """The velocity command the shield flies in place of ``action`` for the UAV of ``nav`` (a ``UavNavEnv``
    in the continuous mode) now: ``safe_velocity`` on its offset, velocity and occupancy window."""
    # the window is centred on the voxel of the body's position at the last kinematics pass
    window_centre = nav.scene.grid.centre_of(nav.sensor.centre_index(nav.data.xpos[nav.sensor.uav_body]))
    offset = nav.position - window_centre
    command = safe_velocity(action, offset, nav.velocity, nav.occupancy_window(), nav.config.velocity_limits)
    return command.astype(np.float32)


def shielded(policy: Any, env) -> Callable[[dict], np.ndarray]:
    """``obs -> action`` of ``policy`` (``pretrained.Policy``) in ``env`` (the env it flies) with the shield."""
    nav = env.unwrapped
    mode = nav.config.action_mode
    model, vec_normalize = policy.loaded.model, policy.loaded.vec_normalize

    def preferences(obs: dict) -> np.ndarray:
        batch = {k: np.asarray(v)[None] for k, v in obs.items()}
        if vec_normalize is not None:
            batch = vec_normalize.normalize_obs(batch)
        with th.no_grad():
            tensor, _ = model.policy.obs_to_tensor(batch)
            if policy.algorithm == "dqn":
                values = model.q_net(tensor)
            else:
                values = model.policy.get_distribution(tensor).distribution.logits
        return values[0].cpu().numpy()

    def act(obs: dict) -> np.ndarray:
        if mode == DISCRETE:
            return np.asarray(masked_argmax(preferences(obs), nav.action_masks()))
        action = np.asarray(policy.predict(obs), dtype=np.float32)
        if mode == CONTINUOUS:
            return shielded_velocity(nav, action)
        if nav.config.waypoint_snap:
            return DIRECTIONS[nearest_safe_move(action.astype(np.float64), nav.action_masks())].astype(np.float32)
        return filter_velocity(action, nav.occupancy_window()).astype(np.float32)

    return act
