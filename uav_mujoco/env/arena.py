"""What the single- and multi-UAV envs share as shells: the physics part and the task part of the current
layout, the layout rule of a reset, and the lazy renderer. ``UavNavEnv`` and ``MultiUavEnv`` inherit it
and add their own API (Gymnasium's, PettingZoo's) over the same two parts."""

from __future__ import annotations

import mujoco
import numpy as np

from uav_mujoco.env.config import EnvConfig
from uav_mujoco.env.physics import UavPhysics
from uav_mujoco.env.task import NavTask
from uav_mujoco.gl import ModelRenderer
from uav_mujoco.scene.build import Scene, build_scene
from uav_mujoco.scene.reuse import ReusedModel


class Arena:
    """The parts of an env of ``n_uavs`` UAVs under ``config``: ``physics`` (None until the first reset)
    and ``task``; ``scene`` and ``data`` are the physics part's."""

    config: EnvConfig
    render_mode: str | None

    def _init_arena(self, config: EnvConfig, n_uavs: int) -> None:
        self.physics: UavPhysics = None  # type: ignore[assignment]
        """Model, data, bodies and substep loop of the current layout's model (None until the first reset)."""
        self.task = NavTask(config, n_uavs)
        self._viewer = ModelRenderer(config.render_height, config.render_width, config.render_camera)
        self._reused = ReusedModel(config.scene) if config.reuse_model else None

    def _next_layout(self, rng: np.random.Generator) -> Scene:
        """The layout of a new episode: drawn from ``rng``, except an empty arena without movers, which has
        one layout only and is built once from a generator of its own (so that the episode a seed gives does
        not depend on the env's history)."""
        scene = self.config.scene
        fixed = scene.kind == "empty" and scene.n_movers == 0
        if self.physics is None or not fixed:
            self._use_scene(build_scene(scene, np.random.default_rng(0) if fixed else rng, reuse=self._reused))
        return self.physics.scene

    def _use_scene(self, scene: Scene) -> None:
        new_model = self.physics is None or self.physics.model is not scene.model
        if new_model:
            self.physics = UavPhysics(scene, self.config.substeps, self.config.position_gain)
        else:
            self.physics.use_scene(scene)
        self.task.use_scene(scene, new_model)

    @property
    def scene(self) -> Scene:
        """The arena of the current episode (None before the first reset)."""
        return self.physics.scene if self.physics is not None else None

    @property
    def data(self) -> mujoco.MjData:
        return self.physics.data if self.physics is not None else None

    def render(self):
        if self.render_mode != "rgb_array" or self.physics is None:
            return None
        return self._viewer.render(self.physics.model, self.physics.data)
