"""Where the command-line tools write by default.

Everything lands under ``outputs/`` (git-ignored) unless the user names a folder, so that following the
README never changes a tracked file; the committed examples are regenerated on purpose by
``training/make_examples.py``.
"""

from __future__ import annotations

from pathlib import Path

OUTPUTS = Path("outputs")
PREVIEWS = OUTPUTS / "previews"
VIDEOS = OUTPUTS / "videos"
