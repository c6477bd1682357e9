"""The repository stays lean: no tracked file over 8 MB and the tracked tree under 45 MB (evidence is CSV and
JSON, figures are drawn again by ``training/plot_runs.py``; an old policy is had back from its commit)."""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
FILE_LIMIT = 8_000_000
TREE_LIMIT = 45_000_000


def tracked_sizes() -> dict[str, int]:
    try:
        out = subprocess.run(
            ["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, check=True, timeout=60
        ).stdout.decode()
    except (OSError, subprocess.CalledProcessError):
        pytest.skip("not a git checkout")
    paths = [p for p in out.split("\0") if p]
    return {p: (ROOT / p).stat().st_size for p in paths if (ROOT / p).is_file()}


def test_no_tracked_file_is_over_8_mb_and_the_tree_is_under_45_mb():
    sizes = tracked_sizes()
    big = {p: n for p, n in sizes.items() if n > FILE_LIMIT}
    assert not big, big
    total = sum(sizes.values())
    largest = sorted(sizes.items(), key=lambda kv: -kv[1])[:5]
    assert total <= TREE_LIMIT, f"{total / 1e6:.1f} MB tracked; the largest: {largest}"


def test_no_figure_is_tracked_in_the_evidence():
    assert not [p for p in tracked_sizes() if p.startswith("results/evidence/") and p.endswith(".png")]
