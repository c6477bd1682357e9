"""Starting a run from a model whose observation held less (``init_from`` across observations).

A model trained without ``obs["offset"]`` (or ``obs["velocity"]``), or with fewer map channels, cannot be
loaded onto envs that add them: SB3 refuses the other observation space. ``widened_model`` builds the new
model under the run's preset, copies every tensor the addition does not touch as it is, and starts the
added inputs' weights at zero, so that the widened model acts exactly as the source did until training
moves them. The tensors an addition touches:

- a vector input: the first layer of every features extractor's goal MLP (``VoxelExtractor.goal_net``),
  whose columns are the vector inputs in the order ``VoxelExtractor.vector_inputs`` gives;
- a map channel (``map_channels`` gains names; the source's keep theirs, in any order): the first
  convolution's input channels (``map_net.0.weight``, copied by channel name) and, because the 27 voxels
  around the UAV reach the heads as raw bits, one 27-column block per channel in the first layer of every
  head that reads the extractor's features (the Q-network, PPO's policy and value MLPs, DDPG's actor and
  critics, whose action columns follow the features).
"""

from __future__ import annotations

from pathlib import Path
from typing import Callable

import gymnasium as gym
import torch as th
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.vec_env import VecEnv

from uav_mujoco.agents.extractor import VoxelExtractor
from uav_mujoco.agents.loading import saved_observation_space
from uav_mujoco.errors import ConfigError

WIDENED_LAYER = "goal_net.0.weight"
"""The state-dict suffix of the one tensor whose columns are the extractor's vector inputs."""
Channels = tuple[str, ...] | None
"""A map's channel names (``map_channels``), or None where they are not known."""
CONV_LAYER = "map_net.0.weight"
"""The state-dict suffix of the first convolution, whose input channels are the map's."""


def dict_space(space: gym.Space) -> gym.spaces.Dict:
    """``space`` as the Dict observation every model here reads; ConfigError for anything else."""
    if not isinstance(space, gym.spaces.Dict):
        raise ConfigError(f"init_from: observation space {space} is invalid: the models here read a Dict observation")
    return space


def added_inputs(
    source: gym.spaces.Dict, target: gym.spaces.Dict, source_channels: Channels = None, target_channels: Channels = None
) -> list[str]:
    """The observation keys ``target`` adds to ``source`` (an added map channel as ``"map:NAME"``) when that
    is all that differs; [] when the two are equal; ConfigError naming the difference otherwise. Map channels
    can only be matched by name: without both channel lists a changed map is refused."""
    if source == target:
        return []
    keys = {name for name, _ in VoxelExtractor.vector_inputs(target)} - {"goal"}
    added = [k for k in target.spaces if k not in source.spaces]
    changed = [k for k in source.spaces if k not in target.spaces or source[k] != target[k]]
    channels: list[str] = []
    if "map" in changed and _channels_added(source["map"], target["map"], source_channels, target_channels):
        assert source_channels is not None and target_channels is not None
        changed.remove("map")
        channels = [f"map:{c}" for c in target_channels if c not in source_channels]
    if changed or not (added or channels) or not set(added) <= keys:
        raise ConfigError(
            f"the observation differs in {sorted(changed + [k for k in added if k not in keys])}; a model can only "
            f"start a run whose observation is its own, adds vector inputs ({', '.join(sorted(keys)) or 'none'}) "
            f"or adds map channels to its own (map_channels: the source's names and new ones)"
        )
    return added + channels


def _channels_added(source: gym.Space, target: gym.Space, source_channels: Channels, target_channels: Channels) -> bool:
    """Whether the map ``target`` only adds named channels to ``source``'s."""
    if source_channels is None or target_channels is None:
        return False
    if not (isinstance(source, gym.spaces.Box) and isinstance(target, gym.spaces.Box)):
        return False
    same_grid = source.shape[1:] == target.shape[1:] and source.dtype == target.dtype
    sizes = source.shape[0] == len(source_channels) and target.shape[0] == len(target_channels)
    return same_grid and sizes and set(source_channels) < set(target_channels)


def _extractor(model: BaseAlgorithm) -> VoxelExtractor:
    extractor = next((m for m in model.policy.modules() if isinstance(m, VoxelExtractor)), None)
    if extractor is None:
        raise ConfigError("init_from: the model has no VoxelExtractor: it was built with another network")
    return extractor


def _channel_sources(source_channels, target_channels) -> list[tuple[int, int]]:
    """(target index, source index) of every target channel the source had."""
    names = list(source_channels or ())
    return [(j, names.index(c)) for j, c in enumerate(target_channels or ()) if c in names]


def _grown_features(value: th.Tensor, tensor: th.Tensor, old: VoxelExtractor, new: VoxelExtractor, pairs) -> th.Tensor:
    """A head's first-layer weight on the wider features: the map and goal features' columns as they
    were, each kept channel's 27 neighbour columns by name, the trailing (action) columns as they were."""
    extra = value.shape[1] - old.features_dim
    if extra < 0 or tensor.shape[1] - new.features_dim != extra or value.shape[0] != tensor.shape[0]:
        raise ConfigError(
            f"init_from: a layer of shape {tuple(value.shape)} cannot take shape {tuple(tensor.shape)}: "
            f"it was built with another network"
        )
    block = 27 if new.neighbours else 0
    head = new.features_dim - block * _channels_of(new)  # the map and goal features
    grown = th.zeros_like(tensor)
    grown[:, :head] = value[:, :head]
    for j, i in pairs:
        grown[:, head + block * j : head + block * (j + 1)] = value[:, head + block * i : head + block * (i + 1)]
    if extra:
        grown[:, -extra:] = value[:, -extra:]
    return grown


def _channels_of(extractor: VoxelExtractor) -> int:
    conv = extractor.map_net[0]
    assert isinstance(conv, th.nn.Conv3d)
    return conv.in_channels


def widened_model(
    source: BaseAlgorithm, target: BaseAlgorithm, source_channels: Channels = None, target_channels: Channels = None
) -> BaseAlgorithm:
    """``target`` (a new model on the wider observation) with ``source``'s weights and step count; the
    new inputs' weights zero. The channel lists name the maps' channels where they differ."""
    old = dict(VoxelExtractor.vector_slices(dict_space(source.observation_space)))
    new = dict(VoxelExtractor.vector_slices(dict_space(target.observation_space)))
    old_extractor, new_extractor = _extractor(source), _extractor(target)
    pairs = _channel_sources(source_channels, target_channels)
    weights = source.policy.state_dict()
    state = target.policy.state_dict()
    for name, tensor in state.items():
        if name not in weights:
            raise ConfigError(f"init_from: the source model has no {name!r}: it was built with another network")
        value = weights[name]
        if value.shape == tensor.shape:
            state[name] = value
        elif name.endswith(WIDENED_LAYER):
            grown = th.zeros_like(tensor)
            for key, columns in new.items():
                if key in old:
                    grown[:, columns] = value[:, old[key]]
            state[name] = grown
        elif name.endswith(CONV_LAYER) and pairs and value.shape[2:] == tensor.shape[2:]:
            grown = th.zeros_like(tensor)
            for j, i in pairs:
                grown[:, j] = value[:, i]
            state[name] = grown
        elif pairs and value.dim() == 2:
            state[name] = _grown_features(value, tensor, old_extractor, new_extractor, pairs)
        else:
            raise ConfigError(
                f"init_from: {name!r} has shape {tuple(value.shape)} in the source model and {tuple(tensor.shape)} "
                f"here: it was built with another network"
            )
    target.policy.load_state_dict(state)
    target.num_timesteps = source.num_timesteps
    return target


def load_widened(
    path: str | Path,
    venv: VecEnv,
    build: Callable[[VecEnv], BaseAlgorithm],
    algorithm_class: type[BaseAlgorithm],
    source_channels: Channels = None,
    target_channels: Channels = None,
) -> tuple[BaseAlgorithm, list[str]] | None:
    """(the model at ``path`` widened to ``venv``'s observation, the keys it adds), where ``build(venv)`` makes
    the new model; None when the observations are equal (load it the usual way). The channel lists (the
    source's record and the run's ``map_channels``) let it add map channels."""
    spaces = dict_space(saved_observation_space(path)), dict_space(venv.observation_space)  # no weights loaded
    added = added_inputs(*spaces, source_channels, target_channels)
    if not added:
        return None
    source = algorithm_class.load(path, device="cpu")
    return widened_model(source, build(venv), source_channels, target_channels), added
