"""uav_mujoco: MuJoCo quadrotor navigation with a ray-cast local voxel map (PPO, DQN, DDPG ready).

Importing the package registers the Gymnasium ids ``uav_mujoco/Perm1-v0`` ... ``uav_mujoco/Perm6-v0``
(the paper's Table III permutations) and ``uav_mujoco/Complex-v0`` (Phase 3: floating obstacles and
tunnels).
"""

from __future__ import annotations

from uav_mujoco import gl

# Offscreen rendering works without a display or GPU through EGL (Mesa); MuJoCo reads MUJOCO_GL when it
# is first imported, so it is settled here, before any other import of mujoco (see gl.prepare).
gl.prepare()

import gymnasium as gym  # noqa: E402

from uav_mujoco.agents.preset import AgentPreset  # noqa: E402
from uav_mujoco.env.config import PERMUTATIONS, EnvConfig, Permutation, permutation_config  # noqa: E402
from uav_mujoco.env.nav_env import UavNavEnv  # noqa: E402
from uav_mujoco.env.rewards import REWARD_PRESETS, TABLE_I_REWARDS, RewardConfig  # noqa: E402
from uav_mujoco.env.sensor import MapConfig, VoxelSensor  # noqa: E402
from uav_mujoco.errors import ConfigError, LayoutError  # noqa: E402
from uav_mujoco.scene.build import Scene, build_scene  # noqa: E402
from uav_mujoco.scene.config import SceneConfig, UavConfig  # noqa: E402

__version__ = "0.1.0"

ENV_IDS = {name: f"uav_mujoco/{name.capitalize()}-v0" for name in PERMUTATIONS}


def _register() -> None:
    for name, env_id in ENV_IDS.items():
        if env_id not in gym.registry:
            gym.register(
                id=env_id,
                entry_point="uav_mujoco.env.nav_env:UavNavEnv",
                kwargs={"permutation": name},
                max_episode_steps=PERMUTATIONS[name].max_episode_steps,
            )


_register()


def load_policy(source):
    """A trained policy and the env it flies: ``load_policy("dqn").make_env("perm6")`` (a committed policy
    by name, a policy folder or a model zip; ``uav_mujoco.agents.pretrained``). Needs the ``train`` extra."""
    from uav_mujoco.agents.pretrained import load_policy as load

    return load(source)


__all__ = [
    "AgentPreset",
    "ENV_IDS",
    "PERMUTATIONS",
    "ConfigError",
    "EnvConfig",
    "LayoutError",
    "MapConfig",
    "Permutation",
    "TABLE_I_REWARDS",
    "REWARD_PRESETS",
    "RewardConfig",
    "Scene",
    "SceneConfig",
    "UavConfig",
    "UavNavEnv",
    "VoxelSensor",
    "build_scene",
    "load_policy",
    "permutation_config",
]
