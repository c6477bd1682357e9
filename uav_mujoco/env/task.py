"""The task part of a step, shared by the single- and multi-UAV envs: each UAV's episode (start and goal),
its action mode, its map sensor, its reward terms, its termination and its observation.

It reads the UAVs' state through the physics part (``physics.UavPhysics``) and flies them through it;
it never steps MuJoCo itself. UAV ``i`` of an arena is index ``i`` everywhere (0 alone in the single-UAV
env). ``step(physics, actions)`` is one control step of the UAVs of ``actions``: their commands are
validated and planned (``actions``), flown (``UavPhysics.fly``), and each gets a ``Transition``.
"""

from __future__ import annotations

from math import inf
from typing import Any, Callable, NamedTuple

import numpy as np

from uav_mujoco.env import rewards
from uav_mujoco.env.actions import ActionMode, make_action_mode
from uav_mujoco.env.config import EnvConfig
from uav_mujoco.env.observation import observe, step_info
from uav_mujoco.env.physics import Crash, UavPhysics
from uav_mujoco.env.rewards import clearance_gap
from uav_mujoco.env.sensor import VoxelSensor
from uav_mujoco.env.spawn import Episode, goal_clearance, sample_episode, spawn_candidates
from uav_mujoco.lattice.planning import GridPlanner
from uav_mujoco.scene.build import Scene

ZERO_TERMS = {name: 0.0 for name in rewards.TERMS}
"""The reward terms of a reset."""


class Transition(NamedTuple):
    """What one control step gave one UAV."""

    observation: dict[str, np.ndarray]
    reward: float
    info: dict[str, Any]
    success: bool
    collision: str
    """'none', 'static', 'dynamic' or 'uav'."""
    crash: Crash | None
    """Where it was and what it touched when it hit, if it did."""

    @property
    def terminated(self) -> bool:
        return self.success or self.collision != "none"


class NavTask:
    """The navigation task of ``n_uavs`` UAVs under ``config``: episodes, action modes, sensors, rewards."""

    def __init__(self, config: EnvConfig, n_uavs: int):
        self.config = config
        self.n_uavs = n_uavs
        self.episodes: list[Episode] = []
        self.sensors: list[VoxelSensor] = []
        self.modes: list[ActionMode] = []
        self.planner: GridPlanner | None = None
        self.steps = [0] * n_uavs
        """Control steps of each UAV since its episode began."""
        self.path_length = [0.0] * n_uavs
        self.distance = [0.0] * n_uavs
        """Each UAV's distance to its goal after its last step (m)."""
        self._visited = np.zeros((n_uavs, 1, 1, 1), dtype=bool)
        """Per UAV, the lattice voxels it has been in since its episode began (for the revisit term)."""
        self._candidates: np.ndarray | None = None

    # -- scene ---------------------------------------------------------------------------------------
    def use_scene(self, scene: Scene, new_model: bool) -> None:
        """Take a new layout; ``new_model``: it is on a model the sensors have not seen (they are rebuilt)."""
        cfg = self.config
        self.planner = GridPlanner(scene.occupied)
        self._visited = np.zeros((self.n_uavs, *scene.occupied.shape), dtype=bool)
        if not new_model:
            for sensor in self.sensors:
                sensor.set_static(scene.occupied)
            return
        self.sensors = []
        for i in range(self.n_uavs):
            others = np.delete(scene.uav_geoms, i)
            dynamic = np.concatenate([scene.mover_geoms, others]).astype(int)  # the other UAVs move too
            self.sensors.append(
                VoxelSensor(scene.model, scene.grid, scene.occupied, dynamic, scene.uav_bodies[i], cfg.map)
            )
        self.modes = [make_action_mode(cfg, scene.grid) for _ in range(self.n_uavs)]

    # -- episodes ------------------------------------------------------------------------------------
    def draw_episodes(self, scene: Scene, rng: np.random.Generator, movers: np.ndarray) -> list[Episode]:
        """A start and goal for every UAV, one after the other, each ``uav_spacing`` from the others'."""
        cfg = self.config
        self._candidates = spawn_candidates(scene, cfg.spawn_clearance)  # the same for every UAV of this layout
        self.episodes = []
        taken: list[np.ndarray] = []
        for _ in range(self.n_uavs):
            episode = self.draw_episode(scene, rng, movers, taken, goal_clearance(cfg.scene))
            self.episodes.append(episode)
            taken += [episode.start, episode.goal]
        return self.episodes

    def draw_episode(self, scene: Scene, rng, movers, taken: list, goal_avoid_radius: float) -> Episode:
        """A start and goal by the spawn rules, ``uav_spacing`` from every point of ``taken`` (the other UAVs'
        starts or positions, and goals), the start ``mover_clearance`` from ``movers``."""
        cfg = self.config
        return sample_episode(
            scene,
            rng,
            cfg.target_distance,
            cfg.distance_tolerance,
            cfg.spawn_clearance,
            avoid=movers,
            avoid_radius=cfg.mover_clearance,
            goal_avoid_radius=goal_avoid_radius,
            planner=self.planner,
            apart=taken,
            apart_radius=cfg.scene.uav_spacing,
            candidates=self._candidates,
        )

    def begin(self, index: int, episode: Episode) -> None:
        """UAV ``index`` starts ``episode``: its counters, its voxel memory and its map's memory reset."""
        self.episodes[index] = episode
        self.sensors[index].reset()
        self.steps[index], self.path_length[index] = 0, 0.0
        self.distance[index] = float(np.linalg.norm(episode.goal - episode.start))
        self._visited[index][:] = False
        if self.config.reward.revisit:  # the memory costs ~7 us a step: kept only where its term counts
            self._visited[index][self.voxel_of(index, episode.start)] = True

    def first(self, physics: UavPhysics, index: int) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """UAV ``index``'s observation and info at the start of its episode."""
        return self.observation(physics, index), self.info(index, ZERO_TERMS, False, "none")[1]

    def voxel_of(self, index: int, position: np.ndarray) -> tuple[int, ...]:
        """The lattice voxel at ``position`` (UAV ``index``'s map centre there), as an index tuple."""
        return tuple(int(v) for v in self.sensors[index].centre_index(position))

    # -- one control step ----------------------------------------------------------------------------
    def step(
        self, physics: UavPhysics, actions: dict[int, Any], on_substep: Callable[[], None] | None = None
    ) -> dict[int, Transition]:
        """One control step of the UAVs of ``actions`` (index -> action; the others stay as they are)."""
        commands, starts, references = {}, {}, {}
        for i, action in actions.items():
            commands[i] = self.modes[i].command(action)
            starts[i] = physics.position(i)
            references[i] = self.modes[i].begin(commands[i], starts[i], physics.velocity(i), physics.substep_times)
        flown = physics.fly(references, on_substep)
        return {
            i: self._transition(physics, i, commands[i], starts[i], flown.collision[i], flown.crashes.get(i))
            for i in actions
        }

    def _transition(
        self, physics: UavPhysics, i: int, command: np.ndarray, start: np.ndarray, collision: str, crash: Crash | None
    ) -> Transition:
        cfg, sensor = self.config, self.sensors[i]
        self.steps[i] += 1
        position = crash.position if crash is not None else physics.position(i)
        self.path_length[i] += float(np.linalg.norm(position - start))
        previous = self.distance[i]
        self.distance[i] = distance = float(np.linalg.norm(self.episodes[i].goal - position))
        collided = collision != "none"
        success = not collided and distance < cfg.goal_epsilon
        revisited = False
        if cfg.reward.revisit:
            voxel = self.voxel_of(i, position)
            revisited = bool(self._visited[i][voxel])
            self._visited[i][voxel] = True
        near = sensor.dynamic_neighbours(physics.data) if cfg.reward.proximity and not collided else 0
        gap = clearance_gap(cfg, sensor, position) if cfg.reward.clearance and not collided else inf
        terms = rewards.step_terms(
            success, collided, previous, distance, command, revisited, near, gap, cfg.clearance_margin
        )
        reward, info = self.info(i, terms, success, collision)
        return Transition(self.observation(physics, i), reward, info, success, collision, crash)

    # -- what a UAV sees -----------------------------------------------------------------------------
    def observation(self, physics: UavPhysics, index: int) -> dict[str, np.ndarray]:
        goal, position, velocity = self.episodes[index].goal, physics.position(index), physics.velocity(index)
        return observe(self.config, self.sensors[index], physics.data, physics.scene.grid, goal, position, velocity)

    def info(self, index: int, terms: dict[str, float], success: bool, collision: str) -> tuple[float, dict]:
        """The reward of ``terms`` and UAV ``index``'s info dict."""
        reward, scaled = self.config.reward.combine(terms)
        episode = self.episodes[index]
        return reward, step_info(
            scaled,
            success,
            collision,
            self.distance[index],
            self.path_length[index],
            episode.start,
            episode.goal,
            episode.optimal_length,
            self.steps[index],
        )
