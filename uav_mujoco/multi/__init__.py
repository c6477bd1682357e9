"""Several learning UAVs in one arena: PettingZoo's Parallel API (``parallel_env``) and its AEC form
(``env``). See ``parallel_env.MultiUavEnv`` for the rules (who ends when, what a UAV–UAV collision does)."""

from __future__ import annotations

from typing import Any

from uav_mujoco.multi.parallel_env import MultiUavEnv, agent_name


def parallel_env(permutation: str = "perm1", n_uavs: int = 2, algorithm: str | None = None, **overrides: Any):
    """``MultiUavEnv(permutation=..., n_uavs=..., algorithm=..., **EnvConfig fields)`` (``uav_spacing=`` too)."""
    return MultiUavEnv(permutation=permutation, n_uavs=n_uavs, algorithm=algorithm, **overrides)


def env(permutation: str = "perm1", n_uavs: int = 2, algorithm: str | None = None, **overrides: Any):
    """The same env in PettingZoo's AEC form (agents act in turn; the physics steps once all have acted)."""
    from pettingzoo.utils.conversions import parallel_to_aec

    return parallel_to_aec(parallel_env(permutation, n_uavs, algorithm, **overrides))


__all__ = ["MultiUavEnv", "agent_name", "env", "parallel_env"]
