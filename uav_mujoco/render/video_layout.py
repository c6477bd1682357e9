"""Frame layouts for videos: a caption band drawn with Pillow, and grids of episodes (montages)."""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np

OUTCOME_COLOURS = {
    "success": (70, 210, 100),
    "static": (235, 80, 70),
    "dynamic": (245, 150, 50),
    "timeout": (235, 205, 70),
}
OUTCOME_TEXT = {
    "success": "SUCCESS",
    "static": "STATIC COLLISION",
    "dynamic": "DYNAMIC COLLISION",
    "timeout": "TIMEOUT",
}
BAND_RGB = (24, 26, 32)
TEXT_RGB = (235, 235, 235)


def _font(size: int):
    from PIL import ImageFont

    try:
        return ImageFont.load_default(size=size)  # scalable with FreeType (Pillow >= 10.1)
    except TypeError:
        return ImageFont.load_default()


def band_height(width: int) -> int:
    """About 4.5 % of the width, a multiple of 8 (video codecs want sizes divisible by 8)."""
    return 8 * max(2, int(round(width * 0.045 / 8)))


def caption(frame: np.ndarray, text: str, outcome: str | None = None) -> np.ndarray:
    """``frame`` under a text band: ``text`` on the left, the episode's outcome (coloured) on the right."""
    from PIL import Image, ImageDraw

    h, w, _ = frame.shape
    band = band_height(w)
    image = Image.new("RGB", (w, h + band), BAND_RGB)
    image.paste(Image.fromarray(frame), (0, band))
    draw = ImageDraw.Draw(image)
    if outcome is not None and outcome not in OUTCOME_TEXT:
        raise ValueError(f"outcome={outcome!r} is invalid: must be one of {', '.join(OUTCOME_TEXT)}")
    label = OUTCOME_TEXT[outcome] if outcome is not None else ""
    pad = max(2, band // 6)
    size = int(band * 0.7)
    font = _font(size)
    while size > 6 and draw.textlength(text, font=font) + draw.textlength(label, font=font) + 3 * pad > w:
        size -= 1  # shrink until the text and the outcome fit side by side
        font = _font(size)
    draw.text((pad, band / 2), text, fill=TEXT_RGB, font=font, anchor="lm")
    if outcome is not None:
        draw.text((w - pad, band / 2), label, fill=OUTCOME_COLOURS[outcome], font=font, anchor="rm")
    return np.asarray(image)


def tile(videos: Sequence[Sequence[np.ndarray]], columns: int | None = None) -> list[np.ndarray]:
    """Episodes side by side in a grid (``columns`` per row; default: about square), frame by frame. A
    shorter episode holds its last frame; empty cells are black. Every frame of every video must have one
    shape."""
    if not videos or any(len(v) == 0 for v in videos):
        raise ValueError("tile() needs at least one video and no empty video")
    shape = videos[0][0].shape
    if any(f.shape != shape for v in videos for f in (v[0], v[-1])):
        raise ValueError(f"every frame must have the shape {shape} to be tiled")
    n = len(videos)
    columns = columns or math.ceil(math.sqrt(n))
    rows = math.ceil(n / columns)
    h, w, c = shape
    out = []
    for t in range(max(len(v) for v in videos)):
        canvas = np.zeros((rows * h, columns * w, c), dtype=np.uint8)
        for i, video in enumerate(videos):
            r, col = divmod(i, columns)
            canvas[r * h : (r + 1) * h, col * w : (col + 1) * w] = video[min(t, len(video) - 1)]
        out.append(canvas)
    return out
