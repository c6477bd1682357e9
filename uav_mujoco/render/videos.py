"""Videos of episodes: smooth real-time frames from the physics states inside each step, captions with
the outcome, mp4/gif files written atomically, contact sheets, and the trainer's short stage videos."""

from __future__ import annotations

import io
import math
from pathlib import Path
from typing import Any, Callable, Iterable

import imageio.v2 as imageio
import numpy as np

from uav_mujoco.atomic import atomic_path, write_bytes_atomic
from uav_mujoco.env.policies import fly_episode, outcome
from uav_mujoco.gl import RenderingUnavailable
from uav_mujoco.render.recording import RolloutRenderer
from uav_mujoco.render.video_layout import caption


def frame_every(config, fps: float | None) -> int | None:
    """Physics substeps between two frames for ``fps`` frames per simulated second (None: one frame per
    env step)."""
    if fps is None:
        return None
    if not fps > 0:
        raise ValueError(f"fps={fps!r} is invalid: must be > 0 (or None for one frame per step)")
    return max(1, int(round(1.0 / (fps * config.scene.timestep))))


def video_fps(config, fps: float | None) -> float:
    """Frames per second that make a video of ``play_episode(fps=fps)`` play in real time."""
    every = frame_every(config, fps)
    return 1.0 / config.period if every is None else 1.0 / (every * config.scene.timestep)


def caption_text(label: str, env) -> str:
    core = env.unwrapped
    return f"{label} | step {core.steps_taken} | {core.distance_to_goal:.1f} m to goal"


class FrameGrabber:
    """The frames (and caption texts) of one episode as it is flown: one after the reset, then one after each
    step (``every`` None) or one every ``every`` physics substeps (``on_substep``), and the final state."""

    def __init__(self, frame: Callable[[], np.ndarray], text: Callable[[], str] | None, every: int | None):
        self.frame, self.text, self.every = frame, text, every
        self.frames: list[np.ndarray] = []
        self.texts: list[str] = []
        self.substeps = 0

    def grab(self) -> None:
        self.frames.append(self.frame())
        if self.text is not None:
            self.texts.append(self.text())

    def after_step(self) -> None:
        """After the reset and after every step: a frame per step, or the reset's frame in smooth mode."""
        if self.every is None or not self.frames:
            self.grab()

    def on_substep(self) -> None:
        self.substeps += 1
        if self.every is not None and self.substeps % self.every == 0:
            self.grab()

    def finish(self, end: str | None, hold_frames: int) -> list[np.ndarray]:
        """The frames with the final state (a collision ends a step early), captioned where there is a text
        (the last one with ``end``, the outcome, recomputed for the final state), the last held."""
        if self.every is not None and self.substeps % self.every:
            self.grab()
        frames = self.frames
        if self.text is not None:
            self.texts[-1] = self.text()  # the final state, after the step's count has moved on
            pairs = list(zip(frames, self.texts))
            frames = [caption(f, t) for f, t in pairs[:-1]] + [caption(*pairs[-1], end)]
        return frames + [frames[-1]] * hold_frames


def play_episode(
    env,
    policy: Callable,
    renderer: RolloutRenderer,
    seed: int,
    on_start: Callable[[], None] | None = None,
    fps: float | None = None,
    label: str | None = None,
    hold: float = 0.0,
) -> tuple[list[np.ndarray], dict]:
    """Frames of one episode (the first after reset) and its final info.

    ``fps`` None: one frame after the reset and after each step. Otherwise frames of the physics states
    inside each step, every ``frame_every`` substeps, so that the video (written at ``video_fps``) plays
    in real time; the overlays' voxel map changes once per step, as the agent's observation does.
    ``label``: each frame gets a caption band (label, step, distance to goal), the last one the episode's
    outcome, held for ``hold`` seconds."""
    core = env.unwrapped
    every = frame_every(core.config, fps)
    text = None if label is None else (lambda: caption_text(label, env))
    grabber = FrameGrabber(renderer.frame, text, every)

    def start() -> None:
        if on_start is not None:
            on_start()
        renderer.reset_trail()

    core.on_substep = grabber.on_substep if every is not None else None
    try:
        info, _ = fly_episode(env, policy, seed, start, grabber.after_step)
    finally:
        core.on_substep = None
    hold_frames = int(round(hold * video_fps(core.config, fps)))
    return grabber.finish(outcome(info) if label is not None else None, hold_frames), info


GIF_COLOURS = 96
"""Palette size of each gif frame (Pillow's median cut): a third of the bytes of a full palette on the example gifs."""


def write_video(frames: Iterable[np.ndarray], path: str | Path, fps: float) -> Path:
    """mp4 (libx264) or gif by the suffix of ``path``, written atomically. Gifs get an adaptive palette per
    frame and Pillow's optimiser (repeated frames merge into one longer frame)."""
    path = Path(path)
    images: list[Any] = list(frames)
    with atomic_path(path) as tmp:
        if path.suffix == ".gif":
            from PIL import Image

            palette = [Image.fromarray(f).quantize(colors=GIF_COLOURS, method=Image.Quantize.MEDIANCUT) for f in images]
            palette[0].save(
                tmp, format="GIF", save_all=True, append_images=palette[1:], duration=1000 / fps, loop=0, optimize=True
            )
        else:
            imageio.mimsave(
                tmp,
                images,
                format="FFMPEG",
                fps=fps,
                codec="libx264",
                quality=7,
                macro_block_size=8,
                ffmpeg_log_level="error",
            )
    return path


def contact_sheet(frames: list[np.ndarray], path: str | Path, columns: int = 4, thumb_width: int = 320) -> Path:
    """A grid of evenly spaced frames, downscaled, as a PNG."""
    columns = max(1, min(columns, len(frames)))
    picks = np.linspace(0, len(frames) - 1, num=min(len(frames), columns * 2)).round().astype(int)
    step = max(1, frames[0].shape[1] // thumb_width)
    thumbs = [frames[i][::step, ::step] for i in picks]
    rows = math.ceil(len(thumbs) / columns)
    h, w, _ = thumbs[0].shape
    sheet = np.full((rows * h, columns * w, 3), 255, dtype=np.uint8)
    for n, thumb in enumerate(thumbs):
        r, c = divmod(n, columns)
        sheet[r * h : (r + 1) * h, c * w : (c + 1) * w] = thumb
    buf = io.BytesIO()
    imageio.imwrite(buf, sheet, format="PNG")
    write_bytes_atomic(path, buf.getvalue())
    return Path(path)


def record_policy_video(
    policy: Callable, env, path: str | Path, seed: int, episodes: int = 1, camera: str = "chase"
) -> Path | None:
    """A short video of ``policy`` flying ``env`` (closed afterwards); returns None (with a warning) when
    rendering is unavailable, so that training never fails because of it."""
    import warnings

    try:
        with RolloutRenderer(env, 480, 360, camera) as renderer:
            frames = []
            for i in range(episodes):
                frames += play_episode(env, policy, renderer, seed + i)[0]
        return write_video(frames, path, fps=video_fps(env.unwrapped.config, None))
    except RenderingUnavailable as error:
        warnings.warn(f"no video recorded: {error}", RuntimeWarning, stacklevel=2)
        return None
    finally:
        env.close()
