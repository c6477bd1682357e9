"""Videos of a multi-UAV episode: every UAV with its own trail and goal in its body colour
(``scene.uav_body.UAV_COLOURS``), from the overview camera, with a caption band counting each outcome."""

from __future__ import annotations

from collections import Counter
from typing import Any, Callable

import mujoco
import numpy as np

from uav_mujoco.gl import fast_render_flags, make_renderer
from uav_mujoco.multi import MultiUavEnv
from uav_mujoco.render.recording import IDENTITY, add_geom, draw_polyline
from uav_mujoco.render.videos import FrameGrabber, frame_every, video_fps
from uav_mujoco.scene.uav_body import UAV_COLOURS

CRASHES = ("static", "dynamic", "uav")


class SwarmRenderer:
    """Renders a ``MultiUavEnv``'s state with each UAV's trail and goal; closed with ``close()``."""

    def __init__(self, env: MultiUavEnv, width: int = 640, height: int = 480, camera: str = "overview"):
        self.env, self.width, self.height, self.camera = env, width, height, camera
        self._renderer: mujoco.Renderer | None = None
        self._model: mujoco.MjModel | None = None
        self._trails: list[list[np.ndarray]] = []

    def reset_trails(self) -> None:
        self._trails = [[] for _ in range(self.env.n_uavs)]

    def frame(self) -> np.ndarray:
        env = self.env
        if env.data is None:
            raise RuntimeError("render after env.reset(): the env has no state yet")
        if self._renderer is None or self._model is not env.scene.model:
            self.close()
            self._renderer = make_renderer(env.scene.model, self.height, self.width, max_geom=12000)
            self._model = env.scene.model
        if len(self._trails) != env.n_uavs:
            self.reset_trails()
        for i, trail in enumerate(self._trails):
            if env.outcomes[i] in CRASHES:
                continue  # parked outside the arena: its trail ends where it hit
            position = env.position(i)
            if not trail or np.linalg.norm(position - trail[-1]) > 1e-3:
                trail.append(position)
        r = self._renderer
        r.update_scene(env.data, camera=self.camera)
        fast_render_flags(r.scene)
        for i, trail in enumerate(self._trails):
            colour = np.array([*UAV_COLOURS[i % len(UAV_COLOURS)], 0.9], dtype=np.float32)
            if len(trail) > 1:
                draw_polyline(r.scene, np.asarray(trail), 0.03, colour)
            goal_colour = colour.copy()
            goal_colour[3] = 0.35
            radius = [env.config.goal_epsilon, 0, 0]
            add_geom(r.scene, mujoco.mjtGeom.mjGEOM_SPHERE, radius, env.episodes[i].goal, IDENTITY, goal_colour)
        return r.render().copy()

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
            self._model = None

    def __enter__(self) -> "SwarmRenderer":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def outcome_counts(outcomes: list[str]) -> str:
    """'3 success, 1 uav' style: how many UAVs ended (or fly on) in each way."""
    counts = Counter(outcomes)
    return ", ".join(
        f"{counts[k]} {k}" for k in ("success", "flying", "static", "dynamic", "uav", "timeout") if counts[k]
    )


def play_swarm(
    env: MultiUavEnv,
    act: Callable[[dict[str, dict[str, np.ndarray]]], dict[str, Any]],
    renderer: SwarmRenderer,
    seed: int,
    fps: float | None = None,
    label: str | None = None,
    hold: float = 0.0,
) -> tuple[list[np.ndarray], list[str]]:
    """Frames of one multi-UAV episode and each UAV's outcome; ``fps`` and ``label`` as in
    ``videos.play_episode`` (the caption counts the UAVs' outcomes so far)."""
    every = frame_every(env.config, fps)
    text = None if label is None else (lambda: f"{label} | step {env.steps_taken} | {outcome_counts(env.outcomes)}")
    grabber = FrameGrabber(renderer.frame, text, every)
    observations, _ = env.reset(seed=seed)
    renderer.reset_trails()
    grabber.after_step()
    env.on_substep = grabber.on_substep if every is not None else None
    try:
        while env.agents:
            observations, *_ = env.step(act({a: observations[a] for a in env.agents}))
            grabber.after_step()
    finally:
        env.on_substep = None
    return grabber.finish(None, int(round(hold * video_fps(env.config, fps)))), list(env.outcomes)
