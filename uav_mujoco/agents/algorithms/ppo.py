"""PPO as the project trains it: SB3's PPO. No training option adds a term to it (the one that did, the
mask cost, was removed unused: CHANGELOG.md), so it keeps SB3's own ``train()``."""

from __future__ import annotations

from typing import Any

from stable_baselines3 import PPO

from uav_mujoco.agents.terms.base import TrainingTerm


class NavPPO(PPO):
    """SB3's PPO; ``terms`` is accepted for the factory's one signature and must be empty."""

    terms: tuple[TrainingTerm, ...] = ()

    def __init__(self, *args: Any, terms: tuple[TrainingTerm, ...] = (), **kwargs: Any):
        if terms:
            raise ValueError(f"terms={[t.name for t in terms]} is invalid for PPO: no option adds a term to it")
        super().__init__(*args, **kwargs)

    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "terms"]
