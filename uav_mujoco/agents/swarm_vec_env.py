"""Parameter sharing for SB3: a multi-UAV env seen as a VecEnv whose every slot is one UAV, so that one
unchanged SB3 model learns from all UAVs at once.

A slot whose UAV ends (goal, collision or its step limit) is ``respawn``-ed at once with a new start and goal
in the same arena, as SB3's vector envs reset a finished slot: its last observation goes to
``infos[i]["terminal_observation"]`` and a step-limit end is marked ``TimeLimit.truncated`` (so that
off-policy targets bootstrap it). Every ``layout_steps`` steps the whole arena is drawn anew (a new layout
and new movers), every flying UAV truncated there."""

from __future__ import annotations

from typing import Any, Sequence

import gymnasium as gym
import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvObs, VecEnvStepReturn

from uav_mujoco.multi import MultiUavEnv
from uav_mujoco.multi.parallel_env import stack_observations


class SwarmVecEnv(VecEnv):
    """``MultiUavEnv`` of N UAVs as a VecEnv of N slots (slot i is ``uav_i``)."""

    def __init__(self, env: MultiUavEnv, seed: int = 0, layout_steps: int | None = None):
        self.env = env
        self.layout_steps = layout_steps or env.config.max_episode_steps
        self._seed = seed
        self._layouts = 0
        self._since_layout = 0
        self._actions: np.ndarray | None = None
        self.render_mode = None
        name = env.possible_agents[0]
        super().__init__(env.n_uavs, env.observation_space(name), env.action_space(name))

    def _stack(self, observations: dict[str, dict[str, np.ndarray]]) -> dict[str, np.ndarray]:
        return stack_observations(observations, self.env.possible_agents)

    def reset(self) -> VecEnvObs:
        observations, _ = self.env.reset(seed=self._seed + self._layouts)
        self._layouts += 1
        self._since_layout = 0
        return self._stack(observations)

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = actions

    def step_wait(self) -> VecEnvStepReturn:
        env, actions = self.env, self._actions
        assert actions is not None, "step_wait() without step_async()"
        names = env.possible_agents
        observations, rewards, terminations, truncations, infos = env.step(
            {name: actions[i] for i, name in enumerate(names)}
        )
        self._since_layout += 1
        new_layout = self._since_layout >= self.layout_steps
        dones = np.zeros(self.num_envs, dtype=bool)
        out_infos: list[dict[str, Any]] = []
        for i, name in enumerate(names):
            info = dict(infos[name])
            ended = terminations[name] or truncations[name] or new_layout
            if ended:
                dones[i] = True
                info["terminal_observation"] = observations[name]
                info["TimeLimit.truncated"] = not terminations[name]
                if not new_layout:
                    observations[name], _ = env.respawn(name)
            out_infos.append(info)
        if new_layout:
            observations, _ = env.reset(seed=self._seed + self._layouts)
            self._layouts += 1
            self._since_layout = 0
        reward = np.array([rewards[n] for n in names], dtype=np.float32)
        return self._stack(observations), reward, dones, out_infos

    def close(self) -> None:
        self.env.close()

    def get_attr(self, attr_name: str, indices=None) -> list[Any]:
        return [getattr(self.env, attr_name) for _ in self._indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        setattr(self.env, attr_name, value)

    def env_method(self, method_name: str, *method_args, indices=None, **method_kwargs) -> list[Any]:
        return [getattr(self.env, method_name)(*method_args, **method_kwargs) for _ in self._indices(indices)]

    def env_is_wrapped(self, wrapper_class: type[gym.Wrapper], indices=None) -> list[bool]:
        return [False for _ in self._indices(indices)]

    def seed(self, seed: int | None = None) -> Sequence[None | int]:
        if seed is not None:
            self._seed, self._layouts = seed, 0
        return [self._seed] * self.num_envs

    def _indices(self, indices) -> list[int]:
        if indices is None:
            return list(range(self.num_envs))
        return [indices] if isinstance(indices, int) else list(indices)
