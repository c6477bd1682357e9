"""Several learning UAVs in one arena, as a PettingZoo ParallelEnv.

Every UAV is a velocity-controlled body of the same MuJoCo model (``SceneConfig.n_uavs``), with its own
start and goal (drawn one UAV after the other, each ``uav_spacing`` from every other UAV's start and goal,
and joined to its goal by an A* path), its own 15³ map (``VoxelSensor``) in which the other UAVs are
occupied like the movers, its own goal vector and its own action mode. One control step moves every
flying UAV within the same physics substeps (the discrete Eq. 1 moves are synchronised).

An agent ends when it reaches its goal — it then **hovers at its goal** and stays an obstacle in the
others' maps, as a real swarm member that has arrived would — or when it collides: it is then **taken out
of the arena** (parked outside, out of every map and contact). A UAV–UAV collision ends both UAVs (an
arrived UAV that is hit keeps its success) and is reported as ``info["collision"] == "uav"``, apart from
``"static"`` and ``"dynamic"`` (mover) hits; it pays the same Table I collision term. Rewards per UAV are
the single-UAV env's Eq. 2 terms. With ``n_uavs=1`` an episode is the single-UAV env's episode of the same
seed, step for step.
"""

from __future__ import annotations

from dataclasses import replace
from math import inf
from typing import Any, Callable, NamedTuple

import gymnasium as gym
import mujoco
import numpy as np
from pettingzoo import ParallelEnv

from uav_mujoco.env import rewards
from uav_mujoco.env.actions import ActionMode, action_space, make_action_mode
from uav_mujoco.env.config import EnvConfig, constructor_config
from uav_mujoco.env.failures import uav_contacts
from uav_mujoco.env.nav_env import MOVER_UPDATE
from uav_mujoco.env.observation import observation_space, observe, step_info
from uav_mujoco.env.rewards import clearance_gap
from uav_mujoco.env.sensor import VoxelSensor
from uav_mujoco.env.shield import safe_moves
from uav_mujoco.env.spawn import Episode, goal_clearance, sample_episode, spawn_candidates
from uav_mujoco.gl import fast_render_flags, make_renderer
from uav_mujoco.lattice.planning import GridPlanner
from uav_mujoco.multi.collisions import record_collisions
from uav_mujoco.scene.build import Scene, build_scene
from uav_mujoco.scene.fleet import parking_position
from uav_mujoco.scene.reuse import ReusedModel


def stack_observations(observations: dict[str, dict[str, np.ndarray]], names: list[str]) -> dict[str, np.ndarray]:
    """The observations of agents ``names``, in that order, as one batch (a leading axis per entry)."""
    keys = observations[names[0]]
    return {k: np.stack([observations[n][k] for n in names]) for k in keys}


class Crash(NamedTuple):
    position: np.ndarray
    """The UAV's centre when it hit (m, world)."""
    contacts: list[tuple[int, np.ndarray]]
    """(the other geom, the world contact point) of each of its contacts then."""


def agent_name(index: int) -> str:
    return f"uav_{index}"


class MultiUavEnv(ParallelEnv):
    """N learning UAVs in one Table III permutation (or the complex scene), PettingZoo's Parallel API.

    ``MultiUavEnv(config, n_uavs=4)`` or ``MultiUavEnv(permutation="perm6", n_uavs=4, algorithm="dqn")`` with
    any EnvConfig field as a keyword; ``uav_spacing`` sets ``SceneConfig.uav_spacing``.
    Agents are ``uav_0`` ... ``uav_{N-1}``; the episode of every agent is
    truncated after ``config.max_episode_steps`` steps."""

    metadata = {"name": "uav_mujoco_multi_v0", "render_modes": ["rgb_array"], "render_fps": 5}

    def __init__(
        self,
        config: EnvConfig | None = None,
        n_uavs: int | None = None,
        render_mode: str | None = None,
        uav_spacing: float | None = None,
        permutation: str | None = None,
        algorithm: str | None = None,
        **overrides: Any,
    ):
        config = constructor_config(config, permutation, algorithm, overrides, "MultiUavEnv")
        scene_fields: dict[str, Any] = {
            k: v for k, v in (("n_uavs", n_uavs), ("uav_spacing", uav_spacing)) if v is not None
        }
        if scene_fields:  # SceneConfig checks the count (and how many fit) before any scene is built
            config = replace(config, scene=replace(config.scene, **scene_fields))
        if render_mode is not None and render_mode != "rgb_array":
            raise ValueError(f"render_mode={render_mode!r} is invalid: must be None or 'rgb_array'")
        self.config = config
        self.n_uavs = config.scene.n_uavs
        self.render_mode = render_mode
        self.metadata = {**self.metadata, "render_fps": 1.0 / config.period}
        self.possible_agents = [agent_name(i) for i in range(self.n_uavs)]
        self.agents: list[str] = []
        self._index = {name: i for i, name in enumerate(self.possible_agents)}
        self._observation_space = observation_space(config)
        self._action_space = action_space(config.action_mode)
        self.scene: Scene = None  # type: ignore[assignment]
        self.data: mujoco.MjData = None
        self.sensors: list[VoxelSensor] = []
        self.modes: list[ActionMode] = []
        self.episodes: list[Episode] = []
        self._reused = ReusedModel(config.scene) if config.reuse_model else None
        self._planner: GridPlanner | None = None
        self._renderer: mujoco.Renderer | None = None
        self._render_model: mujoco.MjModel | None = None
        self._np_random: np.random.Generator | None = None
        self.crashes: dict[str, Crash] = {}
        """Each UAV that crashed in the last step: where it was and what it touched when it hit (it is
        parked outside the arena since)."""
        self.on_substep: Callable[[], None] | None = None
        """Called after every physics substep inside ``step`` (a renderer grabbing smooth frames)."""

    # -- spaces --------------------------------------------------------------------------------------
    def observation_space(self, agent: str) -> gym.spaces.Dict:
        return self._observation_space

    def action_space(self, agent: str) -> gym.Space:
        return self._action_space

    # -- episode -------------------------------------------------------------------------------------
    def reset(self, seed: int | None = None, options: dict | None = None):
        if seed is not None or self._np_random is None:
            self._np_random, _ = gym.utils.seeding.np_random(seed)
        rng, cfg = self._np_random, self.config
        fixed = cfg.scene.kind == "empty" and cfg.scene.n_movers == 0
        if self.scene is None or not fixed:  # the single-UAV env's rule: an empty arena is built once
            self._use_scene(build_scene(cfg.scene, np.random.default_rng(0) if fixed else rng, reuse=self._reused))
        scene = self.scene
        for sensor in self.sensors:
            sensor.reset()
        movers_start = scene.movers.reset()
        self.episodes = []
        taken: list[np.ndarray] = []
        self._candidates = spawn_candidates(scene, cfg.spawn_clearance)  # the same for every UAV of this layout
        for _ in range(self.n_uavs):
            episode = self._draw_episode(rng, movers_start, taken, goal_clearance(cfg.scene))
            self.episodes.append(episode)
            taken += [episode.start, episode.goal]
        data = self.data
        mujoco.mj_resetData(scene.model, data)
        for i, episode in enumerate(self.episodes):
            data.qpos[scene.uav_qpos_of[i]] = episode.start - scene.uav_origin_of[i]
            data.mocap_pos[scene.goal_mocap_of[i]] = episode.goal
        if len(scene.mover_mocap):
            data.mocap_pos[scene.mover_mocap] = movers_start
        mujoco.mj_forward(scene.model, data)
        n = self.n_uavs
        self.agents = list(self.possible_agents)
        self._steps = np.zeros(n, dtype=int)
        """Steps of each UAV since its episode began (its reset or its ``respawn``)."""
        self._path_length = np.zeros(n)
        self._distance = np.array([np.linalg.norm(e.goal - e.start) for e in self.episodes])
        self._flying = np.ones(n, dtype=bool)
        """UAVs still flying to their goals (not arrived, not crashed)."""
        self.outcomes = ["flying"] * n
        """Per UAV: 'flying', 'success', 'static', 'dynamic', 'uav' (collision kinds) or 'timeout'."""
        self._visited[:] = False
        if cfg.reward.revisit:
            for i in range(n):
                self._visited[i][self._voxel_of(i)] = True
        zero = {name: 0.0 for name in rewards.TERMS}
        observations, infos = {}, {}
        for i, name in enumerate(self.agents):
            observations[name] = self._observation(i)
            infos[name] = self._info(i, zero, False, "none")[1]
        return observations, infos

    def _use_scene(self, scene: Scene) -> None:
        cfg = self.config
        same_model = self.scene is not None and self.scene.model is scene.model
        self.scene = scene
        self._planner = GridPlanner(scene.occupied)
        self._visited = np.zeros((self.n_uavs, *scene.occupied.shape), dtype=bool)
        if same_model:
            for sensor in self.sensors:
                sensor.set_static(scene.occupied)
            return
        self.data = mujoco.MjData(scene.model)
        self.sensors = []
        for i in range(self.n_uavs):
            others = np.delete(scene.uav_geoms, i)
            dynamic = np.concatenate([scene.mover_geoms, others]).astype(int)
            self.sensors.append(
                VoxelSensor(scene.model, scene.grid, scene.occupied, dynamic, scene.uav_bodies[i], cfg.map)
            )
        self.modes = [make_action_mode(cfg, scene.grid) for _ in range(self.n_uavs)]
        self._dt = dt = float(scene.model.opt.timestep)
        self._substep_times = dt * np.arange(1, cfg.substeps + 1)
        self._mover_every = max(1, int(round(MOVER_UPDATE / dt)))
        self._uav_of_geom = np.full(scene.model.ngeom, -1, dtype=int)
        self._uav_of_geom[scene.uav_geoms] = np.arange(self.n_uavs)

    @property
    def steps_taken(self) -> int:
        """Control steps since the reset (the longest any UAV has flown in its current episode)."""
        return int(self._steps.max()) if len(self.episodes) else 0

    def position(self, index: int) -> np.ndarray:
        """UAV ``index``'s centre in world coordinates (m)."""
        return self.data.qpos[self.scene.uav_qpos_of[index]] + self.scene.uav_origin_of[index]

    def velocity(self, index: int) -> np.ndarray:
        return self.data.qvel[self.scene.uav_dof_of[index]].copy()

    def _voxel_of(self, index: int) -> tuple[int, ...]:
        return tuple(int(v) for v in self.sensors[index].centre_index(self.position(index)))

    def place_uav(self, index: int, position, velocity=(0.0, 0.0, 0.0)) -> None:
        """Put UAV ``index`` at ``position`` with ``velocity`` (tests and scripted starts); its goal stays."""
        self.data.qpos[self.scene.uav_qpos_of[index]] = (
            np.asarray(position, dtype=float) - self.scene.uav_origin_of[index]
        )
        self.data.qvel[self.scene.uav_dof_of[index]] = np.asarray(velocity, dtype=np.float64)
        mujoco.mj_forward(self.scene.model, self.data)
        self._distance[index] = float(np.linalg.norm(self.episodes[index].goal - self.position(index)))

    def step(self, actions: dict[str, Any]):
        if not self.episodes:
            raise RuntimeError("step() called before reset(): call env.reset() first")
        missing = [name for name in self.agents if name not in actions]
        if missing:
            raise ValueError(f"actions has no entry for {missing}: give an action for every agent in env.agents")
        scene, data, cfg, model = self.scene, self.data, self.config, self.scene.model
        moving = [self._index[name] for name in self.agents]
        commands, starts = {}, {}
        for i in moving:
            commands[i] = self.modes[i].command(actions[agent_name(i)])
            starts[i] = self.position(i)
            self.modes[i].begin(commands[i], starts[i], self.velocity(i), self._substep_times)
        collision = {i: "none" for i in moving}
        ends: dict[int, Crash] = {}
        """Where each UAV that crashed in this step was when it crashed, and its contacts then."""
        movers, mover_every = len(scene.mover_mocap) > 0, self._mover_every
        flying = list(moving)
        for k in range(cfg.substeps):
            if movers and k % mover_every == 0:
                chunk = min(mover_every, cfg.substeps - k) * self._dt
                data.mocap_pos[scene.mover_mocap] = scene.movers.advance(chunk)
            for i in flying:
                position = data.qpos[scene.uav_qpos_of[i]] + scene.uav_origin_of[i]
                data.ctrl[scene.uav_ctrl_of[i]] = self.modes[i].control(k, position)
            mujoco.mj_step(model, data)
            if self.on_substep is not None:
                mujoco.mj_kinematics(model, data)  # the hook sees the poses at qpos (mj_step leaves its start's)
                self.on_substep()
            if data.ncon:
                crashed = record_collisions(self.data, self.scene.geom_kind, self._uav_of_geom, collision, flying)
                for i in crashed:
                    flying.remove(i)
                    ends[i] = Crash(self.position(i), uav_contacts(data, int(scene.uav_geoms[i])))
                if not flying:
                    break
                for i in crashed:  # it stays where it hit until the step ends, then leaves the arena
                    data.ctrl[scene.uav_ctrl_of[i]] = 0.0
                    data.qvel[scene.uav_dof_of[i]] = 0.0
        # mj_step leaves body and geom poses at the last substep's start: bring them to qpos (the maps)
        mujoco.mj_kinematics(model, data)
        self._steps[moving] += 1
        self.crashes = {agent_name(i): crash for i, crash in ends.items()}
        observations, rewards_out, terminations, truncations, infos = {}, {}, {}, {}, {}
        for i in moving:
            position = ends[i].position if i in ends else self.position(i)
            self._path_length[i] += float(np.linalg.norm(position - starts[i]))
            previous = self._distance[i]
            self._distance[i] = float(np.linalg.norm(self.episodes[i].goal - position))
            collided = collision[i] != "none"
            success = not collided and self._distance[i] < cfg.goal_epsilon
            revisited = False
            if cfg.reward.revisit:
                voxel = tuple(int(v) for v in self.sensors[i].centre_index(position))
                revisited = bool(self._visited[i][voxel])
                self._visited[i][voxel] = True
            near = self.sensors[i].dynamic_neighbours(data) if cfg.reward.proximity and not collided else 0
            gap = clearance_gap(cfg, self.sensors[i], position) if cfg.reward.clearance and not collided else inf
            terms = rewards.step_terms(
                success, collided, previous, self._distance[i], commands[i], revisited, near, gap, cfg.clearance_margin
            )
            name = agent_name(i)
            rewards_out[name], infos[name] = self._info(i, terms, success, collision[i])
            observations[name] = self._observation(i)
            terminations[name] = success or collided
            truncations[name] = not terminations[name] and self._steps[i] >= cfg.max_episode_steps
            if success:
                self.outcomes[i] = "success"
                data.ctrl[scene.uav_ctrl_of[i]] = 0.0  # hovers at its goal from now on
            elif collided:
                self.outcomes[i] = collision[i]
            elif truncations[name]:
                self.outcomes[i] = "timeout"
                data.ctrl[scene.uav_ctrl_of[i]] = 0.0
            if terminations[name] or truncations[name]:
                self._flying[i] = False
        parked = [i for i in moving if collision[i] != "none"]
        for i in parked:  # crashed UAVs leave the arena: out of every map and contact
            data.qpos[scene.uav_qpos_of[i]] = np.asarray(parking_position(cfg.scene, i)) - scene.uav_origin_of[i]
            data.qvel[scene.uav_dof_of[i]] = 0.0
        if parked:
            mujoco.mj_kinematics(model, data)
        self.agents = [name for name in self.agents if not (terminations[name] or truncations[name])]
        return observations, rewards_out, terminations, truncations, infos

    def _observation(self, index: int) -> dict[str, np.ndarray]:
        goal = self.episodes[index].goal
        position, velocity = self.position(index), self.velocity(index)
        return observe(self.config, self.sensors[index], self.data, self.scene.grid, goal, position, velocity)

    def _info(self, index: int, terms: dict[str, float], success: bool, collision: str) -> tuple[float, dict]:
        reward, scaled = self.config.reward.combine(terms)
        episode = self.episodes[index]
        return reward, step_info(
            scaled,
            success,
            collision,
            float(self._distance[index]),
            float(self._path_length[index]),
            episode.start,
            episode.goal,
            episode.optimal_length,
            int(self._steps[index]),
        )

    def _draw_episode(self, rng: np.random.Generator, movers, taken: list, goal_avoid_radius: float) -> Episode:
        """A start and goal by the single-UAV env's rules, ``uav_spacing`` from every point of ``taken``
        (the other UAVs' starts or positions, and goals), the start ``mover_clearance`` from ``movers``."""
        cfg = self.config
        return sample_episode(
            self.scene,
            rng,
            cfg.target_distance,
            cfg.distance_tolerance,
            cfg.spawn_clearance,
            avoid=movers,
            avoid_radius=cfg.mover_clearance,
            goal_avoid_radius=goal_avoid_radius,
            planner=self._planner,
            apart=taken,
            apart_radius=cfg.scene.uav_spacing,
            candidates=self._candidates,
        )

    def respawn(self, agent: str) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """Start a new episode for ``agent``, which has ended, in the same arena while the others fly on: a
        new start and goal ``uav_spacing`` from every other UAV's position and goal and from the movers.
        Returns its first observation and info; it is in ``agents`` again (continuous-goal training)."""
        i, cfg, scene, data, rng = self._index[agent], self.config, self.scene, self.data, self._np_random
        if rng is None or not self.episodes:
            raise RuntimeError("respawn() called before reset(): call env.reset() first")
        if agent in self.agents:
            raise ValueError(f"agent={agent!r} is still flying: respawn only an agent that has ended")
        crashed = ("static", "dynamic", "uav")  # parked outside the arena
        others = [j for j in range(self.n_uavs) if j != i and self.outcomes[j] not in crashed]
        taken = [p for j in others for p in (self.position(j), self.episodes[j].goal)]
        episode = self._draw_episode(rng, data.mocap_pos[scene.mover_mocap].copy(), taken, goal_avoid_radius=0.0)
        self.episodes[i] = episode
        self.place_uav(i, episode.start)
        data.ctrl[scene.uav_ctrl_of[i]] = 0.0
        data.mocap_pos[scene.goal_mocap_of[i]] = episode.goal
        self.sensors[i].reset()
        self._visited[i][:] = False
        if cfg.reward.revisit:
            self._visited[i][self._voxel_of(i)] = True
        self._steps[i], self._path_length[i] = 0, 0.0
        self._flying[i], self.outcomes[i] = True, "flying"
        self.agents.append(agent)
        return self._observation(i), self._info(i, {name: 0.0 for name in rewards.TERMS}, False, "none")[1]

    def occupancy_window(self, agent: str) -> np.ndarray:
        """The occupancy layer of ``agent``'s map now (static obstacles, movers and the other UAVs)."""
        return self.sensors[self._index[agent]].window(self.data)[1]

    def action_masks(self, agent: str) -> np.ndarray:
        """(27,) bool: ``agent``'s moves whose voxels its map shows free (``shield.safe_moves``)."""
        return safe_moves(self.occupancy_window(agent))

    # -- rendering -----------------------------------------------------------------------------------
    def render(self):
        if self.render_mode != "rgb_array" or self.data is None:
            return None
        if self._renderer is None or self._render_model is not self.scene.model:
            self.close()
            self._renderer = make_renderer(self.scene.model, self.config.render_height, self.config.render_width)
            self._render_model = self.scene.model
        self._renderer.update_scene(self.data, camera=self.config.render_camera)
        fast_render_flags(self._renderer.scene)
        return self._renderer.render()

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
            self._render_model = None
