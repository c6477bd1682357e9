"""Agents, the fifth layer: the shared Conv3d features extractor (``extractor``), the presets
(``presets``, ``presets/*.toml``), SB3 model factories (``factory``), the DDPG options
(``collision_replay``, ``occupancy_penalty``), model files (``loading``), trained policies with their
env (``pretrained``), evaluation (``evaluation``) and the seed ranges (``seeds``)."""
