"""Agents, the fifth layer: the shared Conv3d features extractor (``extractor``), the agent preset
(``preset.AgentPreset`` with its typed parts in ``hyperparameters``; the preset files in ``presets/*.toml``;
``overrides`` for ``--set``), SB3 model factories (``factory``), the DDPG options (``collision_replay``,
``occupancy_penalty``), model files (``loading``), trained policies with their env (``pretrained``),
evaluation (``evaluation``) and the seed ranges (``seeds``)."""
