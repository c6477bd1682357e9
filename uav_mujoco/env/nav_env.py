"""The Gymnasium navigation env: a thin shell wiring scene, UAV body, voxel sensor and reward terms."""

from __future__ import annotations

from math import inf
from typing import Any, Callable

import gymnasium as gym
import mujoco
import numpy as np

from uav_mujoco.env import rewards
from uav_mujoco.env.actions import ActionMode, action_space, make_action_mode
from uav_mujoco.env.config import PERMUTATIONS, EnvConfig, algorithm_argument, constructor_config, permutation_config
from uav_mujoco.env.mixture import MixedPermutationEnv, is_mixture, mixture_parts
from uav_mujoco.env.observation import observation_space, observe, step_info
from uav_mujoco.env.rewards import clearance_gap
from uav_mujoco.env.sensor import VoxelSensor
from uav_mujoco.env.shield import safe_moves
from uav_mujoco.env.spawn import Episode, goal_clearance, sample_episode
from uav_mujoco.gl import fast_render_flags, make_renderer
from uav_mujoco.lattice.planning import GridPlanner
from uav_mujoco.scene.build import KIND_DYNAMIC, Scene, build_scene
from uav_mujoco.scene.reuse import ReusedModel


class UavNavEnv(gym.Env):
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
        # None until the first reset() builds them (step and render check ``episode`` first)
        self.scene: Scene = None  # type: ignore[assignment]
        self.data: mujoco.MjData = None  # mujoco has no type information: any value type-checks
        self.sensor: VoxelSensor = None  # type: ignore[assignment]
        self.episode: Episode = None  # type: ignore[assignment]
        self.mode: ActionMode = None  # type: ignore[assignment]
        self._renderer: mujoco.Renderer | None = None
        self._render_model: mujoco.MjModel | None = None
        self._planner: GridPlanner | None = None
        self._reused = ReusedModel(config.scene) if config.reuse_model else None
        self._ended = False
        self.on_substep: Callable[[], None] | None = None
        """Called after every physics substep inside ``step`` (a renderer grabbing smooth frames); not copied."""

    # -- episode -------------------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        cfg = self.config
        # An empty arena without movers has one layout only: it is built once, from a generator of its
        # own, so that the episode a seed gives does not depend on the env's history.
        if self.scene is None or not self._layout_is_fixed():
            rng = np.random.default_rng(0) if self._layout_is_fixed() else self.np_random
            self._use_scene(build_scene(cfg.scene, rng, reuse=self._reused))
        scene = self.scene
        self.sensor.reset()
        movers_start = scene.movers.reset()
        self.episode = sample_episode(
            scene,
            self.np_random,
            cfg.target_distance,
            cfg.distance_tolerance,
            cfg.spawn_clearance,
            avoid=movers_start,
            avoid_radius=cfg.mover_clearance,
            goal_avoid_radius=goal_clearance(cfg.scene),
            planner=self._planner,
        )
        data = self.data
        mujoco.mj_resetData(scene.model, data)
        data.qpos[scene.uav_qpos] = self.episode.start
        data.mocap_pos[scene.goal_mocap] = self.episode.goal
        if len(scene.mover_mocap):
            data.mocap_pos[scene.mover_mocap] = movers_start
        mujoco.mj_forward(scene.model, data)
        self._steps = 0
        self._path_length = 0.0
        self._ended = False
        self._distance = self.distance_to_goal
        self._visited[:] = False
        if cfg.reward.revisit:  # the memory costs ~7 us a step: kept only where its term counts
            self._visited[self._voxel_of(self.position)] = True
        _, info = self._info(terms={name: 0.0 for name in rewards.TERMS}, success=False, collision="none")
        return self._observation(), info

    def _use_scene(self, scene: Scene) -> None:
        cfg = self.config
        same_model = self.scene is not None and self.scene.model is scene.model
        self.scene = scene
        self._planner = GridPlanner(scene.occupied)
        self._visited = np.zeros(scene.occupied.shape, dtype=bool)
        """Lattice voxels the UAV has been in since the reset (for the revisit term)."""
        if same_model:
            self.sensor.set_static(scene.occupied)
            return
        self.data = mujoco.MjData(scene.model)
        self.sensor = VoxelSensor(scene.model, scene.grid, scene.occupied, scene.mover_geoms, scene.uav_body, cfg.map)
        self.mode = make_action_mode(cfg, scene.grid)
        self._dt = dt = float(scene.model.opt.timestep)
        self._substep_times = dt * np.arange(1, cfg.substeps + 1)
        self._mover_every = max(1, int(round(MOVER_UPDATE / dt)))

    def _layout_is_fixed(self) -> bool:
        return self.config.scene.kind == "empty" and self.config.scene.n_movers == 0

    @property
    def steps_taken(self) -> int:
        """Steps since the last reset."""
        return self._steps

    @property
    def distance_to_goal(self) -> float:
        """Distance from the UAV to the goal in m, now (also between steps, during ``on_substep``)."""
        return float(np.linalg.norm(self.episode.goal - self.position))

    @property
    def position(self) -> np.ndarray:
        """The UAV's centre in world coordinates (m), read from its slide joints."""
        return self.data.qpos[self.scene.uav_qpos].copy()

    @property
    def velocity(self) -> np.ndarray:
        """The UAV's velocity in m/s."""
        return self.data.qvel[self.scene.uav_dof].copy()

    def _voxel_of(self, position: np.ndarray) -> tuple[int, ...]:
        """The lattice voxel the UAV is in (the sensor's map centre), as an index tuple."""
        return tuple(int(i) for i in self.sensor.centre_index(position))

    def place_uav(self, position, velocity=(0.0, 0.0, 0.0)) -> None:
        """Put the UAV at ``position`` with ``velocity`` (for tests and scripted starts); the goal stays."""
        self.data.qpos[self.scene.uav_qpos] = np.asarray(position, dtype=np.float64)
        self.data.qvel[self.scene.uav_dof] = np.asarray(velocity, dtype=np.float64)
        mujoco.mj_forward(self.scene.model, self.data)
        self._distance = self.distance_to_goal

    def step(self, action):
        if self.episode is None:
            raise RuntimeError("step() called before reset(): call env.reset() first")
        if self._ended:
            raise RuntimeError(
                "step() called after the episode terminated (success or collision): call env.reset() first"
            )
        mode, scene, data, cfg = self.mode, self.scene, self.data, self.config
        command = mode.command(action)
        start = self.position
        model, qpos, times = scene.model, scene.uav_qpos, self._substep_times
        mode.begin(command, start, self.velocity, times)
        collision = "none"
        movers, mover_every = len(scene.mover_mocap) > 0, self._mover_every
        for k in range(cfg.substeps):
            if movers and k % mover_every == 0:
                chunk = min(mover_every, cfg.substeps - k) * self._dt
                data.mocap_pos[scene.mover_mocap] = scene.movers.advance(chunk)
            data.ctrl[:3] = mode.control(k, data.qpos[qpos])
            mujoco.mj_step(model, data)
            if self.on_substep is not None:
                mujoco.mj_kinematics(model, data)  # the hook sees the poses at qpos (mj_step leaves its start's)
                self.on_substep()
            if data.ncon:
                collision = self._collision_kind()
                if collision != "none":
                    break
        # mj_step leaves body and geom poses at the last substep's start: bring them to qpos, so that the
        # map (built from data.xpos) is centred on the voxel obs["offset"] is measured in
        mujoco.mj_kinematics(model, data)
        position = self.position
        self._path_length += float(np.linalg.norm(position - start))
        previous, self._distance = self._distance, float(np.linalg.norm(self.episode.goal - position))
        collided = collision != "none"
        success = not collided and self._distance < cfg.goal_epsilon
        revisited = False
        if cfg.reward.revisit:
            voxel = self._voxel_of(position)
            revisited = bool(self._visited[voxel])
            self._visited[voxel] = True
        near = self.sensor.dynamic_neighbours(data) if cfg.reward.proximity and not collided else 0
        gap = clearance_gap(cfg, self.sensor, position) if cfg.reward.clearance and not collided else inf
        terms = rewards.step_terms(
            success, collided, previous, self._distance, command, revisited, near, gap, cfg.clearance_margin
        )
        self._steps += 1
        self._ended = success or collided
        reward, info = self._info(terms, success, collision)
        return self._observation(), reward, self._ended, False, info

    def occupancy_window(self) -> np.ndarray:
        """The occupancy layer of the map at the UAV's position now (static obstacles and movers), whatever
        channels the observation holds; the sensor's state is left untouched."""
        return self.sensor.window(self.data)[1]

    def action_masks(self) -> np.ndarray:
        """(27,) bool: the moves whose voxels the map shows free (``shield.safe_moves``; hover always), for
        the discrete mode and snapped waypoints (the interface of sb3-contrib's maskable algorithms)."""
        return safe_moves(self.occupancy_window())

    def _collision_kind(self) -> str:
        scene, data = self.scene, self.data
        pairs = data.contact.geom[: data.ncon]
        others = np.where(pairs[:, 0] == scene.uav_geom, pairs[:, 1], pairs[:, 0])
        touching = (pairs == scene.uav_geom).any(axis=1)
        if not touching.any():
            return "none"
        kinds = scene.geom_kind[others[touching]]
        return "dynamic" if (kinds == KIND_DYNAMIC).any() else "static"

    def _observation(self) -> dict[str, np.ndarray]:
        return observe(
            self.config, self.sensor, self.data, self.scene.grid, self.episode.goal, self.position, self.velocity
        )

    def _info(self, terms: dict[str, float], success: bool, collision: str) -> tuple[float, dict[str, Any]]:
        reward, scaled = self.config.reward.combine(terms)
        episode = self.episode
        return reward, step_info(
            scaled,
            success,
            collision,
            self._distance,
            self._path_length,
            episode.start,
            episode.goal,
            episode.optimal_length,
            self._steps,
        )

    # -- rendering -----------------------------------------------------------------------------------
    def render(self):
        if self.render_mode != "rgb_array" or self.data is None:
            return None
        if self._renderer is None or self._render_model is not self.scene.model:
            self._close_renderer()
            self._renderer = make_renderer(self.scene.model, self.config.render_height, self.config.render_width)
            self._render_model = self.scene.model
        self._renderer.update_scene(self.data, camera=self.config.render_camera)
        fast_render_flags(self._renderer.scene)
        return self._renderer.render()

    def _close_renderer(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
            self._render_model = None

    def close(self) -> None:
        self._close_renderer()
        super().close()

    # -- copying -------------------------------------------------------------------------------------
    def __getstate__(self) -> dict[str, Any]:
        """Everything but the renderer (a GL context cannot be copied; a copy makes its own lazily)."""
        state = self.__dict__.copy()
        state["_renderer"] = None
        state["_render_model"] = None
        state["on_substep"] = None
        return state


MOVER_UPDATE = 0.1
"""Seconds between mover position updates within a step: a mover (at most ~1 m/s) jumps at most 0.1 m,
less than the 0.4 m contact distance of a mover and the UAV, so it cannot pass through the UAV unseen."""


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
