"""Trained policies with the env they were trained for: ``load_policy("dqn").make_env("perm6")``.

The committed policies live in the repository's ``results/policies/<name>/`` (``model.zip``, VecNormalize
statistics where the policy has them, and ``policy.json``: how it was trained and the env settings it
flies). A model zip holds pickled Python objects: load one only from a source you trust, as with any
Stable-Baselines3 model.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from uav_mujoco.agents.evaluation import predict_action
from uav_mujoco.agents.loading import MODEL_FILE, POLICY_FILE, LoadedModel, load_model
from uav_mujoco.errors import ConfigError

COMMITTED = ("ppo", "dqn", "ddpg")
"""The committed single-UAV policies, one per algorithm."""
EXTRA = ("ddpg_snap", "dqn_rehearsal", "ppo_rehearsal")
"""Further committed single-UAV policies: the DDPG that chooses among the 27 voxel moves through snapped
waypoints (the one ``ddpg`` continues on continuous velocity commands), the DQN that ``dqn``
continues with the mask margin (and ``multi`` with several UAVs), and the PPO that ``ppo`` continues
with a revisit cost."""
SHARED = ("multi",)
"""The committed shared policies (one model flying every UAV of a multi-UAV arena)."""
NAMED = (*COMMITTED, *EXTRA, *SHARED)
"""The committed policies, by name (``results/policies/<name>``)."""
NAMED_ALGORITHMS = {
    "ppo": "ppo",
    "dqn": "dqn",
    "ddpg": "ddpg",
    "ddpg_snap": "ddpg",
    "dqn_rehearsal": "dqn",
    "ppo_rehearsal": "ppo",
    "multi": "dqn",
}
"""Each committed policy's algorithm."""
POLICIES_DIR = Path(__file__).resolve().parents[2] / "results" / "policies"


class Policy:
    """A trained SB3 model, its VecNormalize statistics and its env settings."""

    def __init__(self, name: str, loaded: LoadedModel):
        self.name, self.loaded = name, loaded

    @property
    def algorithm(self) -> str:
        return self.loaded.algorithm

    @property
    def meta(self) -> dict[str, Any]:
        """The policy's record (policy.json, or what its run folder says)."""
        return self.loaded.meta

    @property
    def model(self):
        return self.loaded.model

    def predict(self, obs: dict, deterministic: bool = True) -> np.ndarray:
        """The action for one observation of ``make_env``'s env (or a batch, with a leading axis)."""
        return predict_action(self.loaded.model, self.loaded.vec_normalize, obs, deterministic)

    __call__ = predict

    def make_env(self, permutation: str = "perm6", **env_kwargs):
        """The env this policy was trained for, in ``permutation`` (a Table III name, ``complex`` or a
        mixture such as ``perm2+perm6``); ``env_kwargs`` change EnvConfig fields other than its reward,
        action mode and map."""
        return self.loaded.make_env(permutation, **env_kwargs)

    def make_swarm(self, permutation: str = "perm6", n_uavs: int = 4, **env_kwargs):
        """A multi-UAV env (``uav_mujoco.multi.MultiUavEnv``) of ``n_uavs`` UAVs, each flying the env this
        policy was trained for (its map channels, action mode and env options)."""
        from uav_mujoco.multi import MultiUavEnv

        return MultiUavEnv(self.loaded.preset.env_config(permutation, **env_kwargs), n_uavs=n_uavs)

    def __repr__(self) -> str:
        return f"Policy({self.name!r}, algorithm={self.algorithm!r}, path={str(self.loaded.path)!r})"


def source_error(flag: str, source: str) -> str | None:
    """A CLI's one-line error for a ``flag`` value that is neither a committed name nor an existing path."""
    if source in NAMED or Path(source).exists():
        return None
    return f"{flag}={source!r} is invalid: give {', '.join(NAMED)} or an existing policy folder or zip"


def load_policy(source: str | Path) -> Policy:
    """A committed policy by name (``"ppo"``, ``"dqn"``, ``"ddpg"``, the shared ``"multi"``), a policy folder,
    or a model zip (inside its run folder, or beside a policy.json). ConfigError names what is valid."""
    text = str(source)
    if text in NAMED:
        folder = POLICIES_DIR / text
        if not (folder / MODEL_FILE).exists():
            raise ConfigError(
                f"policy={text!r}: the committed policies are read from {POLICIES_DIR}, which this install "
                f"lacks; install from a clone of the repository (pip install -e .) or give a policy folder"
            )
        return Policy(text, load_model(folder))
    path = Path(source)
    valid = f"one of {', '.join(NAMED)} (the committed policies), a policy folder or a model .zip"
    if not path.exists():
        raise ConfigError(f"policy={text!r} is invalid: no such policy or file; give {valid}")
    if path.is_dir() and not (path / POLICY_FILE).exists():
        raise ConfigError(
            f"policy={text!r} is invalid: the folder has no {POLICY_FILE} (the env settings the policy flies); "
            f"give {valid}, or export a run's model with training/export_policy.py"
        )
    try:
        loaded = load_model(path)
    except ValueError as error:
        raise ConfigError(f"policy={text!r} is invalid: {error}") from None
    name = path.name if path.is_dir() else f"{path.parent.name}/{path.stem}"
    return Policy(name, loaded)
