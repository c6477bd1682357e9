"""The Gymnasium navigation env: a thin shell wiring scene, UAV body, voxel sensor and reward terms."""
from __future__ import annotations

from dataclasses import replace
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np

from . import rewards
from .actions import action_space, to_command
from .env_config import EnvConfig, permutation_config
from .errors import ConfigError
from .gl import fast_render_flags, make_renderer
from .planning import GridPlanner
from .rewards import RewardConfig
from .scene import KIND_DYNAMIC, Scene, build_scene
from .sensor import VoxelSensor
from .spawn import Episode, sample_episode

class UavNavEnv(gym.Env):
    """Fly a velocity-controlled quadrotor to a 3D goal, seeing a local voxel map and the goal vector.

    ``UavNavEnv(config)``, or ``UavNavEnv(permutation="perm3", reward="dqn", action_mode="discrete")``
    with any EnvConfig field as a keyword. Each reset builds a fresh layout from ``reset(seed=...)``.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 5}

    def __init__(self, config: EnvConfig | None = None, render_mode: str | None = None,
                 permutation: str | None = None, **overrides: Any):
        if config is not None and permutation is not None:
            raise ValueError("give either config or permutation, not both")
        if config is None:
            config = permutation_config(permutation or "perm1", **overrides)
        elif overrides:
            unknown = set(overrides) - set(EnvConfig.__dataclass_fields__)
            if unknown:
                raise ConfigError(f"UavNavEnv overrides {sorted(unknown)} are invalid: valid EnvConfig fields are "
                                  f"{sorted(EnvConfig.__dataclass_fields__)}")
            if isinstance(overrides.get("reward"), str):
                overrides["reward"] = RewardConfig.preset(overrides["reward"])
            config = replace(config, **overrides)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode={render_mode!r} is invalid: must be None or 'rgb_array'")
        self.config = config
        self.render_mode = render_mode
        self.metadata = {**self.metadata, "render_fps": int(round(1.0 / config.control_period))}
        self.action_space = action_space(config.action_mode)
        n = config.map.size
        bound = float(np.linalg.norm(config.scene.arena_size))
        self.observation_space = gym.spaces.Dict({
            "map": gym.spaces.Box(0, 1, shape=(len(config.map.channels), n, n, n), dtype=np.uint8),
            "goal": gym.spaces.Box(-bound, bound, shape=(3,), dtype=np.float32),
        })
        self.scene: Scene | None = None
        self.data: mujoco.MjData | None = None
        self.sensor: VoxelSensor | None = None
        self.episode: Episode | None = None
        self._renderer: mujoco.Renderer | None = None
        self._render_model: mujoco.MjModel | None = None
        self._planner: GridPlanner | None = None

    # -- episode -------------------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        cfg = self.config
        # an empty arena without movers has one layout only: it is built once and reused
        if self.scene is None or not self._layout_is_fixed():
            self.scene = build_scene(cfg.scene, self.np_random)
            self._planner = GridPlanner(self.scene.occupied)
            self.data = mujoco.MjData(self.scene.model)
            self.sensor = VoxelSensor(self.scene.model, self.scene.grid, self.scene.occupied, self.scene.mover_geoms,
                                      self.scene.uav_body, cfg.map)
        scene = self.scene
        self.sensor.reset()
        movers_start = scene.movers.reset()
        self.episode = sample_episode(scene, self.np_random, cfg.target_distance, cfg.distance_tolerance,
                                      cfg.spawn_clearance, avoid=movers_start, avoid_radius=cfg.mover_clearance,
                                      goal_avoid_radius=cfg.scene.mover_radius + cfg.scene.uav.collision_radius + 0.1,
                                      planner=self._planner)
        data = self.data
        mujoco.mj_resetData(scene.model, data)
        data.qpos[scene.uav_qpos] = self.episode.start
        data.mocap_pos[scene.goal_mocap] = self.episode.goal
        if len(scene.mover_mocap):
            data.mocap_pos[scene.mover_mocap] = movers_start
        mujoco.mj_forward(scene.model, data)
        self._steps = 0
        self._path_length = 0.0
        self._position = self.episode.start.copy()
        self._distance = float(np.linalg.norm(self.episode.goal - self._position))
        info = self._info(terms={name: 0.0 for name in rewards.TERMS}, success=False, collision="none")
        info.pop("_reward")
        return self._observation(), info

    def _layout_is_fixed(self) -> bool:
        return self.config.scene.kind == "empty" and self.config.scene.n_movers == 0

    def step(self, action):
        if self.episode is None:
            raise RuntimeError("step() called before reset(): call env.reset() first")
        command = to_command(self.config.action_mode, action)
        scene, data, cfg = self.scene, self.data, self.config
        v_max = cfg.scene.uav.max_speed
        discrete = cfg.action_mode == "discrete"
        if discrete:  # Eq. 1: P_{t+1} = P_t + dP on the voxel lattice, flown by the velocity servos
            target = scene.grid.centre_of(scene.grid.index_of(self._position) + command.astype(int))
        else:
            data.ctrl[:3] = command * v_max
        if len(scene.mover_mocap):
            data.mocap_pos[scene.mover_mocap] = scene.movers.advance(cfg.control_period)
        collision = "none"
        model = scene.model
        qpos = scene.uav_qpos
        for _ in range(cfg.substeps):
            if discrete:
                data.ctrl[:3] = np.clip(cfg.position_gain * (target - data.qpos[qpos]), -v_max, v_max)
            mujoco.mj_step(model, data)
            if data.ncon:
                collision = self._collision_kind()
                if collision != "none":
                    break
        position = data.qpos[scene.uav_qpos].copy()
        self._path_length += float(np.linalg.norm(position - self._position))
        self._position = position
        previous, self._distance = self._distance, float(np.linalg.norm(self.episode.goal - position))
        collided = collision != "none"
        success = not collided and self._distance < cfg.goal_epsilon
        terms = {
            "goal": rewards.goal_term(success),
            "collision": rewards.collision_term(collided),
            "dist": rewards.dist_term(previous, self._distance),
            "time": rewards.time_term(),
            "step": rewards.step_term(command),
        }
        self._steps += 1
        info = self._info(terms, success, collision)
        reward = info.pop("_reward")
        return self._observation(), reward, success or collided, False, info

    def _collision_kind(self) -> str:
        scene, data = self.scene, self.data
        pairs = data.contact.geom[:data.ncon]
        others = np.where(pairs[:, 0] == scene.uav_geom, pairs[:, 1], pairs[:, 0])
        touching = (pairs == scene.uav_geom).any(axis=1)
        if not touching.any():
            return "none"
        kinds = scene.geom_kind[others[touching]]
        return "dynamic" if (kinds == KIND_DYNAMIC).any() else "static"

    def _observation(self) -> dict[str, np.ndarray]:
        return {
            "map": self.sensor.observe(self.data),
            "goal": (self.episode.goal - self._position).astype(np.float32),
        }

    def _info(self, terms: dict[str, float], success: bool, collision: str) -> dict[str, Any]:
        reward, scaled = self.config.reward.combine(terms)
        return {
            **scaled,
            "_reward": reward,
            "is_success": bool(success),
            "collision": collision,
            "distance_to_goal": self._distance,
            "path_length": self._path_length,
            "start_goal_distance": float(np.linalg.norm(self.episode.goal - self.episode.start)),
            "optimal_path_length": self.episode.optimal_length,
            "steps": self._steps,
        }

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
