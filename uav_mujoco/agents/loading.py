"""Saving and loading trained models: the one place that knows the files a model consists of.

A saved model is ``NAME.zip`` (SB3) plus, for algorithms trained under ``VecNormalize``,
``NAME_vecnormalize.pkl`` beside it. A *policy folder* (``results/policies/<algo>/``) holds
``model.zip`` (+ ``model_vecnormalize.pkl``) and ``policy.json``: how it was trained and, under
``"preset"``, its ``AgentPreset`` (``to_dict``), from which ``load_model`` rebuilds its env.
"""

from __future__ import annotations

import json
import pickle
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from stable_baselines3.common.save_util import json_to_data
from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

from uav_mujoco.agents.factory import ALGORITHM_CLASSES
from uav_mujoco.agents.preset import DEFAULT_CONV2_PADDING, ENV_FIXED, AgentPreset
from uav_mujoco.atomic import atomic_path, write_bytes_atomic
from uav_mujoco.errors import ConfigError

POLICY_FILE = "policy.json"
MODEL_FILE = "model.zip"


def vecnormalize_path(model_path: str | Path) -> Path:
    """Where the VecNormalize statistics of the model saved at ``model_path`` live."""
    path = Path(model_path)
    return path.with_name(path.stem + "_vecnormalize.pkl")


def save_model(model, path: str | Path, venv=None) -> None:
    """Write ``model`` (and ``venv``'s statistics when it is a VecNormalize) atomically."""
    path = Path(path)
    with atomic_path(path, suffix=".zip") as tmp:
        model.save(tmp)
    if isinstance(venv, VecNormalize):
        with atomic_path(vecnormalize_path(path)) as tmp:
            venv.save(tmp)


def restore_statistics(path: Path, venv) -> None:
    """Give a VecNormalize ``venv`` the statistics saved beside the model at ``path`` (where there are any):
    the return's, and the observations' where they are normalised. Read without ``VecNormalize.load``,
    which refuses a model's statistics on a wider observation (a widened ``init_from``) even where they
    hold none of the observation's."""
    stats = vecnormalize_path(path)
    if not (isinstance(venv, VecNormalize) and stats.exists()):
        return
    with stats.open("rb") as file:
        saved = pickle.load(file)
    venv.ret_rms = saved.ret_rms
    if saved.norm_obs:
        if saved.observation_space != venv.observation_space:
            raise ConfigError(
                f"init_from: {stats} normalises observations of another space: start from it on its own observation"
            )
        venv.obs_rms = saved.obs_rms


def saved_data(path: str | Path) -> dict[str, Any]:
    """The readable ``data`` record of an SB3 zip (its settings, without loading torch)."""
    try:
        with zipfile.ZipFile(path) as archive:
            return json.loads(archive.read("data"))
    except (OSError, KeyError, zipfile.BadZipFile, json.JSONDecodeError) as error:
        raise ValueError(f"model={str(path)!r} is invalid: not a readable SB3 model zip ({error})") from None


def saved_observation_space(path: str | Path) -> Any:
    """The observation space an SB3 zip records (its ``data`` entry, without loading the weights)."""
    return json_to_data(json.dumps({"observation_space": saved_data(path)["observation_space"]}))["observation_space"]


def infer_algorithm(path: str | Path) -> str:
    """'ppo', 'dqn' or 'ddpg' from the policy class recorded in an SB3 zip."""
    data = saved_data(path)
    module = str(data.get("policy_class", {}).get("__module__", ""))
    for marker, algorithm in (("dqn", "dqn"), ("td3", "ddpg"), ("common.policies", "ppo")):
        if marker in module:
            return algorithm
    raise ValueError(
        f"model={str(path)!r}: cannot tell its algorithm from policy module {module!r}; "
        f"pass the algorithm (one of {', '.join(ALGORITHM_CLASSES)})"
    )


def saved_architecture(path: str | Path) -> dict[str, Any]:
    """The network settings an SB3 zip was built with, as the presets' ``[policy]`` keys name them
    (``net_arch``, ``conv2_padding``), read from its readable ``policy_kwargs`` without loading torch."""
    kwargs = saved_data(path).get("policy_kwargs", {})
    extractor = kwargs.get("features_extractor_kwargs") or {}
    architecture: dict[str, Any] = {"conv2_padding": int(extractor.get("conv2_padding", DEFAULT_CONV2_PADDING))}
    if isinstance(kwargs.get("net_arch"), list):
        architecture["net_arch"] = list(kwargs["net_arch"])
    return architecture


@dataclass
class LoadedModel:
    algorithm: str
    model: object
    vec_normalize: VecNormalize | None
    path: Path
    meta: dict
    """The policy's record (policy.json, or what its run folder says)."""
    preset: AgentPreset
    """The agent preset it was trained with: the env it flies comes from here."""

    def make_env(self, permutation: str, **env_kwargs):
        """The env this model flies (``preset.make_env``); ``env_kwargs`` change EnvConfig fields other than
        the ones it was trained with (``max_episode_steps``, ``observe_velocity`` ...). ValueError when that
        env's observations are not the model's (a zip moved out of its run folder lost its settings)."""
        fixed = sorted(set(env_kwargs) & {*ENV_FIXED, "preset", "algorithm"})
        if fixed:
            raise ValueError(
                f"make_env({fixed[0]}=...) is invalid: a policy flies the {fixed[0]} it was trained with "
                f"(its policy.json); change other EnvConfig fields only"
            )
        env = self.preset.make_env(permutation, **env_kwargs)
        expected = getattr(self.model, "observation_space", None)
        if expected is not None and env.observation_space != expected:
            env.close()
            raise ValueError(
                f"model={str(self.path)!r} expects observations {expected}, but its saved settings "
                f"(map_channels={list(self.preset.map_channels)}, env={self.preset.env}) give "
                f"{env.observation_space}: keep the model inside its run folder (whose config.json holds "
                f"them) or export it with training/export_policy.py into a policy folder"
            )
        return env


LEGACY_ENV_KEYS = ("reward", "reward_scales", "action_mode", "map_channels", "env")
"""The env keys policy folders held before they held the whole preset."""


def saved_preset(algorithm: str, meta: dict, where: str) -> AgentPreset:
    """The agent preset of a model's record: its ``"preset"``; for a record from before presets were saved,
    the algorithm's paper preset with the record's env keys (Table I reward and the paper's action mode
    where it names none: hyperparameters do not matter to flying)."""
    if "preset" in meta:
        return AgentPreset.from_dict(meta["preset"], f"{where} preset")
    legacy = {k: meta[k] for k in LEGACY_ENV_KEYS if k in meta}
    return AgentPreset.load(algorithm).with_changes(legacy, where)


def resolve_model_path(path: str | Path) -> Path:
    """A model zip itself, or the ``model.zip`` of a policy folder."""
    path = Path(path)
    if path.is_dir():
        path = path / MODEL_FILE
    if not path.exists():
        raise ValueError(
            f"model={str(path)!r} is invalid: no such file (give a model .zip or a policy folder holding {MODEL_FILE})"
        )
    return path


def model_record(path: Path, algorithm: str | None = None) -> tuple[str, dict, AgentPreset]:
    """(algorithm, record, agent preset) of the model zip at ``path``, without loading its weights: the record
    is the policy.json beside a policy folder's model.zip, or what its run folder's config.json says."""
    meta_path = path.parent / POLICY_FILE
    meta = json.loads(meta_path.read_text()) if path.name == MODEL_FILE and meta_path.exists() else {}
    algorithm = algorithm or meta.get("algorithm") or infer_algorithm(path)
    if algorithm not in ALGORITHM_CLASSES:
        raise ValueError(f"algorithm={algorithm!r} is invalid: must be one of {', '.join(ALGORITHM_CLASSES)}")
    if "preset" not in meta and not any(k in meta for k in LEGACY_ENV_KEYS):
        meta = {**meta, **_run_folder_record(path, algorithm)}
    return algorithm, meta, saved_preset(algorithm, meta, str(meta_path if meta else path))


def load_model(path: str | Path, algorithm: str | None = None) -> LoadedModel:
    """Load a model zip or a policy folder, with its VecNormalize statistics where it has them, and the
    agent preset it was trained with (from policy.json, or the config.json of its run folder)."""
    path = resolve_model_path(path)
    algorithm, meta, preset = model_record(path, algorithm)
    model = ALGORITHM_CLASSES[algorithm].load(path, device="cpu")
    stats = vecnormalize_path(path)
    vec_normalize = None
    if stats.exists():  # the statistics' wrapper needs an env of the model's spaces
        vec_normalize = VecNormalize.load(str(stats), DummyVecEnv([lambda: preset.make_env("perm1")]))
        vec_normalize.training = False
        vec_normalize.norm_reward = False
    return LoadedModel(algorithm, model, vec_normalize, path, meta, preset)


def run_folder_of(path: str | Path) -> Path | None:
    """The curriculum run folder (the one holding config.json) a model file lies in, or None."""
    for folder in list(Path(path).parents)[:4]:
        if (folder / "config.json").exists():
            return folder
    return None


def _run_folder_record(path: Path, algorithm: str) -> dict:
    """``{"preset": ...}`` of a model inside a curriculum run folder (from its config.json), or {}."""
    folder = run_folder_of(path)
    if folder is None:
        return {}
    try:
        return {"preset": json.loads((folder / "config.json").read_text())["presets"][algorithm]}
    except (json.JSONDecodeError, KeyError, TypeError):
        return {}


def export_policy(model_path: str | Path, folder: str | Path, meta: dict) -> Path:
    """Copy a trained model (and its statistics) into a policy folder with ``policy.json``."""
    source, folder = Path(model_path), Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    write_bytes_atomic(folder / MODEL_FILE, source.read_bytes())
    stats = vecnormalize_path(source)
    if stats.exists():
        write_bytes_atomic(vecnormalize_path(folder / MODEL_FILE), stats.read_bytes())
    write_bytes_atomic(folder / POLICY_FILE, json.dumps(meta, indent=2, sort_keys=True).encode())
    return folder
