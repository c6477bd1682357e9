"""The Gymnasium navigation env: a thin shell over the physics part (``physics.UavPhysics``: model, data,
UAV body, substeps, movers, contacts) and the task part (``task.NavTask``: episode, action mode, sensor,
reward terms, termination, observation), for one UAV; ``multi.parallel_env`` is the same two for many."""

from __future__ import annotations

from typing import Any, Callable

import gymnasium as gym
import numpy as np

from uav_mujoco.env.actions import ActionMode, action_space
from uav_mujoco.env.arena import Arena
from uav_mujoco.env.config import PERMUTATIONS, EnvConfig, algorithm_argument, constructor_config, permutation_config
from uav_mujoco.env.mixture import MixedPermutationEnv, is_mixture, mixture_parts
from uav_mujoco.env.observation import observation_space
from uav_mujoco.env.sensor import VoxelSensor
from uav_mujoco.env.shield import safe_moves
from uav_mujoco.env.spawn import Episode


class UavNavEnv(Arena, gym.Env):
    """Fly a velocity-controlled quadrotor to a 3D goal, seeing a local voxel map and the goal vector.

    ``UavNavEnv(config)``, or ``UavNavEnv(permutation="perm3", algorithm="dqn")`` with any EnvConfig field
    as a keyword (``algorithm`` sets the paper's reward and action mode of that algorithm; ``preset=`` is its
    older name). A discrete step lands on the target voxel centre at rest (see ``actions.DiscreteMoves``).
    Each reset builds a fresh layout from ``reset(seed=...)``.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 5}

    def __init__(
        self,
        config: EnvConfig | None = None,
        render_mode: str | None = None,
        permutation: str | None = None,
        algorithm: str | None = None,
        **overrides: Any,
    ):
        config = constructor_config(config, permutation, algorithm, overrides, "UavNavEnv")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode={render_mode!r} is invalid: must be None or 'rgb_array'")
        self.config = config
        self.render_mode = render_mode
        self.metadata = {**self.metadata, "render_fps": 1.0 / config.period}
        self.action_space = action_space(config.action_mode)
        self.observation_space = observation_space(config)
        self._init_arena(config, n_uavs=1)
        self._ended = False
        self.on_substep: Callable[[], None] | None = None
        """Called after every physics substep inside ``step`` (a renderer grabbing smooth frames); not copied."""

    # -- episode -------------------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        scene, task = self._next_layout(self.np_random), self.task
        movers_start = scene.movers.reset()
        episode = task.draw_episodes(scene, self.np_random, movers_start)[0]
        self.physics.reset([episode.start], [episode.goal], movers_start)
        task.begin(0, episode)
        self._ended = False
        return task.first(self.physics, 0)

    # -- the parts, by the names the env has always had ----------------------------------------------
    @property
    def sensor(self) -> VoxelSensor:
        """The UAV's map sensor."""
        return self.task.sensors[0]

    @property
    def mode(self) -> ActionMode:
        """The UAV's action mode (its controller)."""
        return self.task.modes[0]

    @property
    def episode(self) -> Episode:
        """The current episode's start and goal (None before the first reset)."""
        return self.task.episodes[0] if self.task.episodes else None  # type: ignore[return-value]

    @property
    def steps_taken(self) -> int:
        """Steps since the last reset."""
        return self.task.steps[0]

    @property
    def distance_to_goal(self) -> float:
        """Distance from the UAV to the goal in m, now (also between steps, during ``on_substep``)."""
        return float(np.linalg.norm(self.episode.goal - self.position))

    @property
    def position(self) -> np.ndarray:
        """The UAV's centre in world coordinates (m)."""
        return self.physics.position(0)

    @property
    def velocity(self) -> np.ndarray:
        """The UAV's velocity in m/s."""
        return self.physics.velocity(0)

    def place_uav(self, position, velocity=(0.0, 0.0, 0.0)) -> None:
        """Put the UAV at ``position`` with ``velocity`` (for tests and scripted starts); the goal stays."""
        self.physics.place(0, position, velocity)
        self.task.distance[0] = self.distance_to_goal

    def step(self, action):
        if self.episode is None:
            raise RuntimeError("step() called before reset(): call env.reset() first")
        if self._ended:
            raise RuntimeError(
                "step() called after the episode terminated (success or collision): call env.reset() first"
            )
        out = self.task.step(self.physics, {0: action}, self.on_substep)[0]
        self._ended = out.terminated
        return out.observation, out.reward, out.terminated, False, out.info

    def occupancy_window(self) -> np.ndarray:
        """The occupancy layer of the map at the UAV's position now (static obstacles and movers), whatever
        channels the observation holds; the sensor's state is left untouched."""
        return self.sensor.window(self.data)[1]

    def action_masks(self) -> np.ndarray:
        """(27,) bool: the moves whose voxels the map shows free (``shield.safe_moves``; hover always), for
        the discrete mode and snapped waypoints (the interface of sb3-contrib's maskable algorithms)."""
        return safe_moves(self.occupancy_window())

    # -- rendering -----------------------------------------------------------------------------------
    def close(self) -> None:
        self._viewer.close()
        super().close()

    # -- copying -------------------------------------------------------------------------------------
    def __getstate__(self) -> dict[str, Any]:
        """Everything but the substep hook (a copy renders with a GL context of its own, made lazily)."""
        return {**self.__dict__, "on_substep": None}


def make_env(permutation: str, algorithm: str | None = None, **overrides: Any) -> gym.Env:
    """The one env recipe: a Table III permutation's ``UavNavEnv`` under its ``TimeLimit``.

    ``algorithm`` ('ppo', 'dqn', 'ddpg') sets the paper's reward and action mode of that algorithm;
    ``overrides`` set any EnvConfig field (an explicit ``reward`` or ``action_mode`` wins). A mixture name,
    ``perm2+perm6``, gives a ``MixedPermutationEnv`` whose every episode draws one of its permutations."""
    algorithm = algorithm_argument(algorithm, overrides)
    return env_of_configs(permutation, lambda name: permutation_config(name, algorithm, **overrides))


def env_of_configs(permutation: str, config_of: Callable[[str], EnvConfig]) -> gym.Env:
    """The env of ``permutation`` (a Table III name, or a mixture ``perm2+perm6``) whose every part is the
    ``UavNavEnv`` of ``config_of(part)`` under its ``TimeLimit``: how ``make_env`` and an agent preset's
    ``make_env`` build their envs."""
    if is_mixture(permutation):
        names = mixture_parts(permutation, tuple(PERMUTATIONS))
        return MixedPermutationEnv([env_of_configs(n, config_of) for n in names], names)
    config = config_of(permutation)
    return gym.wrappers.TimeLimit(UavNavEnv(config), config.max_episode_steps)
