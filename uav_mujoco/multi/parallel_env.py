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
from typing import Any, Callable

import gymnasium as gym
import numpy as np
from pettingzoo import ParallelEnv

from uav_mujoco.env.actions import action_space
from uav_mujoco.env.arena import Arena
from uav_mujoco.env.config import EnvConfig, constructor_config
from uav_mujoco.env.observation import observation_space
from uav_mujoco.env.physics import Crash
from uav_mujoco.env.shield import safe_moves
from uav_mujoco.env.spawn import Episode
from uav_mujoco.scene.fleet import parking_position

__all__ = ["Crash", "MultiUavEnv", "agent_name", "stack_observations"]


def stack_observations(observations: dict[str, dict[str, np.ndarray]], names: list[str]) -> dict[str, np.ndarray]:
    """The observations of agents ``names``, in that order, as one batch (a leading axis per entry)."""
    keys = observations[names[0]]
    return {k: np.stack([observations[n][k] for n in names]) for k in keys}


def agent_name(index: int) -> str:
    return f"uav_{index}"


class MultiUavEnv(Arena, ParallelEnv):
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
        self._init_arena(config, self.n_uavs)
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
        rng, task = self._np_random, self.task
        scene = self._next_layout(rng)
        movers_start = scene.movers.reset()
        episodes = task.draw_episodes(scene, rng, movers_start)
        self.physics.reset([e.start for e in episodes], [e.goal for e in episodes], movers_start)
        self.agents = list(self.possible_agents)
        self._flying = np.ones(self.n_uavs, dtype=bool)
        """UAVs still flying to their goals (not arrived, not crashed)."""
        self.outcomes = ["flying"] * self.n_uavs
        """Per UAV: 'flying', 'success', 'static', 'dynamic', 'uav' (collision kinds) or 'timeout'."""
        self.crashes = {}
        observations, infos = {}, {}
        for i, episode in enumerate(episodes):
            task.begin(i, episode)
        for i, name in enumerate(self.agents):
            observations[name], infos[name] = task.first(self.physics, i)
        return observations, infos

    # -- the parts, by the names the env has always had ----------------------------------------------
    @property
    def sensors(self):
        """Each UAV's map sensor."""
        return self.task.sensors

    @property
    def modes(self):
        """Each UAV's action mode (its controller)."""
        return self.task.modes

    @property
    def episodes(self) -> list[Episode]:
        """Each UAV's current start and goal (empty before the first reset)."""
        return self.task.episodes

    @property
    def steps_taken(self) -> int:
        """Control steps since the reset (the longest any UAV has flown in its current episode)."""
        return max(self.task.steps) if self.task.episodes else 0

    def position(self, index: int) -> np.ndarray:
        """UAV ``index``'s centre in world coordinates (m)."""
        return self.physics.position(index)

    def velocity(self, index: int) -> np.ndarray:
        return self.physics.velocity(index)

    def place_uav(self, index: int, position, velocity=(0.0, 0.0, 0.0)) -> None:
        """Put UAV ``index`` at ``position`` with ``velocity`` (tests and scripted starts); its goal stays."""
        self.physics.place(index, position, velocity)
        self.task.distance[index] = float(np.linalg.norm(self.episodes[index].goal - self.position(index)))

    def step(self, actions: dict[str, Any]):
        if not self.episodes:
            raise RuntimeError("step() called before reset(): call env.reset() first")
        missing = [name for name in self.agents if name not in actions]
        if missing:
            raise ValueError(f"actions has no entry for {missing}: give an action for every agent in env.agents")
        cfg, physics = self.config, self.physics
        moving = {self._index[name]: actions[name] for name in self.agents}
        out = self.task.step(physics, moving, self.on_substep)
        self.crashes = {agent_name(i): t.crash for i, t in out.items() if t.crash is not None}
        observations, rewards_out, terminations, truncations, infos = {}, {}, {}, {}, {}
        for i, t in out.items():
            name = agent_name(i)
            observations[name], rewards_out[name], infos[name] = t.observation, t.reward, t.info
            terminations[name] = t.terminated
            truncations[name] = not t.terminated and self.task.steps[i] >= cfg.max_episode_steps
            if t.success:
                self.outcomes[i] = "success"
                physics.hold(i)  # hovers at its goal from now on
            elif t.collision != "none":
                self.outcomes[i] = t.collision
            elif truncations[name]:
                self.outcomes[i] = "timeout"
                physics.hold(i)
            if terminations[name] or truncations[name]:
                self._flying[i] = False
        parked = [i for i, t in out.items() if t.collision != "none"]  # out of every map and contact
        physics.park(parked, [np.asarray(parking_position(cfg.scene, i)) for i in parked])
        self.agents = [name for name in self.agents if not (terminations[name] or truncations[name])]
        return observations, rewards_out, terminations, truncations, infos

    def respawn(self, agent: str) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """Start a new episode for ``agent``, which has ended, in the same arena while the others fly on: a
        new start and goal ``uav_spacing`` from every other UAV's position and goal and from the movers.
        Returns its first observation and info; it is in ``agents`` again (continuous-goal training)."""
        i, scene, data, rng = self._index[agent], self.scene, self.data, self._np_random
        if rng is None or not self.episodes:
            raise RuntimeError("respawn() called before reset(): call env.reset() first")
        if agent in self.agents:
            raise ValueError(f"agent={agent!r} is still flying: respawn only an agent that has ended")
        crashed = ("static", "dynamic", "uav")  # parked outside the arena
        others = [j for j in range(self.n_uavs) if j != i and self.outcomes[j] not in crashed]
        taken = [p for j in others for p in (self.position(j), self.episodes[j].goal)]
        movers = data.mocap_pos[scene.mover_mocap].copy()
        episode = self.task.draw_episode(scene, rng, movers, taken, goal_avoid_radius=0.0)
        self.task.begin(i, episode)
        self.place_uav(i, episode.start)
        self.physics.hold(i)
        data.mocap_pos[scene.goal_mocap_of[i]] = episode.goal
        self._flying[i], self.outcomes[i] = True, "flying"
        self.agents.append(agent)
        return self.task.first(self.physics, i)

    def occupancy_window(self, agent: str) -> np.ndarray:
        """The occupancy layer of ``agent``'s map now (static obstacles, movers and the other UAVs)."""
        return self.sensors[self._index[agent]].window(self.data)[1]

    def action_masks(self, agent: str) -> np.ndarray:
        """(27,) bool: ``agent``'s moves whose voxels its map shows free (``shield.safe_moves``)."""
        return safe_moves(self.occupancy_window(agent))

    # -- rendering -----------------------------------------------------------------------------------
    def close(self) -> None:
        self._viewer.close()
