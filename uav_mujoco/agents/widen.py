"""Starting a run from a model whose observation held fewer vector inputs (``init_from`` across observations).

A model trained without ``obs["offset"]`` (or ``obs["velocity"]``) cannot be loaded onto envs that add it:
SB3 refuses the other observation space. The only weights such an input touches are the first layer of
every features extractor's goal MLP (``VoxelExtractor.goal_net``), whose columns are the vector inputs in
the order ``VoxelExtractor.vector_inputs`` gives. ``widened_model`` builds the new model under the run's
preset, copies every other tensor as it is, copies that layer's columns by input name and starts the new
inputs' columns at zero, so that the widened model acts exactly as the source did until training moves them.
"""

from __future__ import annotations

from pathlib import Path
from typing import Callable

import gymnasium as gym
import torch as th
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.vec_env import VecEnv

from uav_mujoco.agents.extractor import VoxelExtractor
from uav_mujoco.errors import ConfigError

WIDENED_LAYER = "goal_net.0.weight"
"""The state-dict suffix of the one tensor whose columns are the extractor's vector inputs."""


def dict_space(space: gym.Space) -> gym.spaces.Dict:
    """``space`` as the Dict observation every model here reads; ConfigError for anything else."""
    if not isinstance(space, gym.spaces.Dict):
        raise ConfigError(f"init_from: observation space {space} is invalid: the models here read a Dict observation")
    return space


def added_inputs(source: gym.spaces.Dict, target: gym.spaces.Dict) -> list[str]:
    """The observation keys ``target`` adds to ``source`` when that is all that differs; [] when the two
    are equal; ConfigError naming the difference otherwise."""
    if source == target:
        return []
    keys = {name for name, _ in VoxelExtractor.vector_inputs(target)} - {"goal"}
    added = [k for k in target.spaces if k not in source.spaces]
    changed = [k for k in source.spaces if k not in target.spaces or source[k] != target[k]]
    if changed or not added or not set(added) <= keys:
        raise ConfigError(
            f"the observation differs in {sorted(changed + [k for k in added if k not in keys])}; a model can only "
            f"start a run whose observation is its own or adds vector inputs ({', '.join(sorted(keys)) or 'none'})"
        )
    return added


def widened_model(source: BaseAlgorithm, target: BaseAlgorithm) -> BaseAlgorithm:
    """``target`` (a new model on the wider observation) with ``source``'s weights and step count; the
    new inputs' weights zero."""
    old = dict(VoxelExtractor.vector_slices(dict_space(source.observation_space)))
    new = dict(VoxelExtractor.vector_slices(dict_space(target.observation_space)))
    weights = source.policy.state_dict()
    state = target.policy.state_dict()
    for name, tensor in state.items():
        if name not in weights:
            raise ConfigError(f"init_from: the source model has no {name!r}: it was built with another network")
        value = weights[name]
        if name.endswith(WIDENED_LAYER) and value.shape != tensor.shape:
            grown = th.zeros_like(tensor)
            for key, columns in new.items():
                if key in old:
                    grown[:, columns] = value[:, old[key]]
            state[name] = grown
        elif value.shape != tensor.shape:
            raise ConfigError(
                f"init_from: {name!r} has shape {tuple(value.shape)} in the source model and {tuple(tensor.shape)} "
                f"here: it was built with another network"
            )
        else:
            state[name] = value
    target.policy.load_state_dict(state)
    target.num_timesteps = source.num_timesteps
    return target


def load_widened(
    path: str | Path, venv: VecEnv, build: Callable[[VecEnv], BaseAlgorithm], algorithm_class: type[BaseAlgorithm]
) -> tuple[BaseAlgorithm, list[str]] | None:
    """(the model at ``path`` widened to ``venv``'s observation, the keys it adds), where ``build(venv)`` makes
    the new model; None when the observations are equal (load it the usual way)."""
    source = algorithm_class.load(path, device="cpu")
    added = added_inputs(dict_space(source.observation_space), dict_space(venv.observation_space))
    if not added:
        return None
    return widened_model(source, build(venv)), added
