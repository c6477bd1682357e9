"""What a result was made with: the commit of the checkout, the package versions, the CPU, and the sha256 of
the model a row read. ``policy.json`` (``recipe_run``) and every evaluation row (``training/evaluate.py``)
record them, so that a figure can be tied to the file and the code it came from."""

from __future__ import annotations

import hashlib
import platform
import subprocess
from importlib import metadata
from pathlib import Path

PACKAGES = ("mujoco", "gymnasium", "stable-baselines3", "torch", "numpy", "numba", "pettingzoo")
"""The packages whose versions a result records."""


def package_versions() -> dict[str, str]:
    out = {"python": platform.python_version()}
    for name in PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = "absent"
    return out


def git_state() -> dict:
    """The commit of the checkout the package runs from, and whether tracked files differ from it."""
    root = Path(__file__).resolve().parents[2]

    def git(*args: str) -> str | None:
        try:
            done = subprocess.run(["git", "-C", str(root), *args], capture_output=True, text=True, timeout=10)
        except (OSError, subprocess.TimeoutExpired):
            return None
        return done.stdout.strip() if done.returncode == 0 else None

    commit = git("rev-parse", "HEAD")
    dirty = git("status", "--porcelain", "--untracked-files=no")
    return {"git_commit": commit, "git_dirty": bool(dirty) if commit else None}


def cpu_model() -> str:
    """The processor's model name (``/proc/cpuinfo``), or what ``platform`` knows where that is missing."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def file_sha256(path: str | Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def row_provenance(model: str | Path | None, state: dict | None = None, packages: dict | None = None) -> dict:
    """The provenance columns of one evaluation row: the sha256 of the model file it read (empty for a
    baseline), the commit (with ``+dirty`` where tracked files differed) and the package versions."""
    state = git_state() if state is None else state
    packages = package_versions() if packages is None else packages
    commit = state.get("git_commit") or ""
    return {
        "model_sha256": file_sha256(model) if model is not None else "",
        "commit": commit + ("+dirty" if commit and state.get("git_dirty") else ""),
        "packages": ";".join(f"{k}={v}" for k, v in packages.items()),
    }
