"""What a new user meets: light imports and fast --help, run reports as they happen, outputs that stay
out of the tracked tree, a chase camera that keeps the UAV in view, previews with the UAV in free space."""

from __future__ import annotations

import io
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import uav_mujoco  # noqa: F401  (settles MUJOCO_GL before mujoco is imported)
from uav_mujoco.env.baselines import make_baseline
from uav_mujoco.env.nav_env import make_env
from uav_mujoco.env.policies import fly_episode
from uav_mujoco.render.recording import RolloutRenderer
from uav_mujoco.training.reporting import Reporter, evaluation_line, results_table, stage_rows

ROOT = Path(__file__).resolve().parent.parent

MODULES_AFTER = (
    "import atexit, runpy, sys\n"
    "atexit.register(lambda: print('LOADED', *sorted({{'torch', 'trimesh', 'stable_baselines3'}} & set(sys.modules)),"
    " file=sys.stderr))\n"
    "sys.argv = [{script!r}, '--help']\n"
    "runpy.run_path({script!r}, run_name='__main__')\n"
)


def _loaded_by_help(script: Path) -> set[str]:
    result = subprocess.run(
        [sys.executable, "-c", MODULES_AFTER.format(script=str(script))],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=ROOT,
    )
    assert result.returncode == 0, result.stderr[-2000:]
    assert "usage:" in result.stdout
    line = [ln for ln in result.stderr.splitlines() if ln.startswith("LOADED")][-1]
    return set(line.split()[1:])


def test_importing_the_package_loads_neither_torch_nor_trimesh():
    code = "import sys, uav_mujoco; print(sorted({'torch', 'trimesh', 'stable_baselines3'} & set(sys.modules)))"
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert result.returncode == 0, result.stderr[-2000:]
    assert result.stdout.strip() == "[]"


@pytest.mark.parametrize("script", ["run_curriculum.py", "record.py", "evaluate.py", "export_policy.py"])
def test_help_is_parsed_before_the_heavy_imports(script):
    assert _loaded_by_help(ROOT / "training" / script) == set()


ROW = {
    "algorithm": "dqn",
    "stage": 2,
    "permutation": "perm2",
    "timesteps": 12000,
    "stage_timesteps": 8000,
    "wall_time": 300.0,
    "success_rate": 0.85,
    "static_collision_rate": 0.1,
    "dynamic_collision_rate": 0.05,
    "timeout_rate": 0.0,
    "spl": 0.61,
}


def test_an_evaluation_is_one_labelled_line():
    line = evaluation_line("dqn perm2 [stage 2/6]", ROW, 16000, 0.9)
    assert line == (
        "dqn perm2 [stage 2/6] step 8,000/16,000: success 0.85 (best 0.90), collisions 0.10 static / "
        "0.05 dynamic, timeouts 0.00, SPL 0.61"
    )


def test_the_end_table_has_one_row_per_stage_with_its_wall_time():
    rows = [
        dict(ROW, stage=1, permutation="perm1", wall_time=100.0, success_rate=0.9),
        dict(ROW, stage=1, permutation="perm1", wall_time=160.0, success_rate=0.95),
        dict(ROW, wall_time=400.0),
    ]
    assert [(r["stage"], seconds) for r, seconds in stage_rows(rows)] == [(1, 160.0), (2, 240.0)]
    lines = results_table({"dqn": rows}).splitlines()
    assert lines[0].split() == [
        "algorithm",
        "stage",
        "success",
        "best",
        "static",
        "dynamic",
        "SPL",
        "steps",
        "wall",
        "time",
    ]
    assert lines[2].split() == [
        "dqn",
        "1",
        "perm1",
        "0.95",
        "0.95",
        "0.10",
        "0.05",
        "0.61",
        "8,000",
        "2",
        "min",
        "40",
        "s",
    ]
    assert lines[3].split()[:5] == ["dqn", "2", "perm2", "0.85", "0.85"]


def test_reports_in_a_log_file_are_plain_lines():
    out = io.StringIO()  # not a terminal: no bar is drawn
    reporter = Reporter(bar=True, stream=out)
    reporter.start_stage("ppo perm1 [stage 1/2]", 1000, 0)
    reporter.advance(500)
    reporter.evaluation("ppo perm1 [stage 1/2]", ROW, 1000, 0.85)
    reporter.close_bar()
    lines = out.getvalue().splitlines()
    assert lines[0] == "ppo perm1 [stage 1/2] start: 1,000 steps budget"
    assert lines[1].startswith("ppo perm1 [stage 1/2] step 8,000/1,000: success 0.85")
    assert len(lines) == 2 and "\r" not in out.getvalue()


RECORD_DEFAULTS_SMALL = "--policy astar --permutation perm2 --episodes 1 --width 160 --height 120 --gif".split()


def _git_ignored(path: str) -> bool:
    return subprocess.run(["git", "check-ignore", "-q", path], cwd=ROOT).returncode == 0


@pytest.mark.skipif(shutil.which("git") is None or not (ROOT / ".git").exists(), reason="needs the git checkout")
def test_readme_commands_with_defaults_write_only_git_ignored_files(tmp_path):
    """The preview, record and export commands of the README, run with their defaults from a copy of the
    repository root: every file they write lies under a path the repository ignores."""
    commands = [
        [sys.executable, "-m", "uav_mujoco.preview", "--kind", "static", "--width", "160", "--height", "120"],
        [sys.executable, str(ROOT / "training" / "record.py"), *RECORD_DEFAULTS_SMALL],
        [sys.executable, "-m", "uav_mujoco.export", "--uav", "--out", "outputs/my_uav/"],
    ]
    for command in commands:
        result = subprocess.run(command, capture_output=True, text=True, timeout=300, cwd=tmp_path)
        assert result.returncode == 0, result.stderr[-2000:]
    written = sorted(str(p.relative_to(tmp_path)) for p in tmp_path.rglob("*") if p.is_file())
    assert len(written) >= 5, written
    assert all(w.startswith("outputs/") and _git_ignored(w) for w in written), written


def test_the_chase_camera_keeps_the_uav_in_view():
    """A* episodes among walls: in every frame, pixels of the UAV's mesh are seen (they change when the
    mesh is made invisible). The camera had to pull in for some frames, or the test would prove nothing."""
    env = make_env("perm4")
    follower = make_baseline("astar", env, seed=0)
    seen, pulled = [], 0
    with RolloutRenderer(env, 160, 120, "chase") as renderer:
        full = None

        def after() -> None:
            nonlocal pulled, full
            renderer.frame()
            seen.append(renderer.uav_pixels())
            gap = float(np.linalg.norm(renderer._eye - env.unwrapped.position))
            full = gap if full is None else max(full, gap)
            pulled += gap < 2.0  # the chase camera sits sqrt(5) = 2.24 m from the UAV

        for seed in range(1_000_000, 1_000_010):
            fly_episode(env, follower, seed, follower.reset, after)
    assert full == pytest.approx(5**0.5, abs=0.05)
    assert pulled >= 3
    assert min(seen) >= 20, seen


def test_voxel_boxes_between_the_camera_and_the_uav_are_not_drawn():
    from uav_mujoco.render.recording import _segment_hits_box

    a, b = np.zeros(3), np.array([2.0, 0.0, 0.0])
    assert _segment_hits_box(a, b, np.array([1.0, 0.0, 0.0]), np.full(3, 0.2))
    assert not _segment_hits_box(a, b, np.array([1.0, 1.0, 0.0]), np.full(3, 0.2))
    assert not _segment_hits_box(a, b, np.array([3.0, 0.0, 0.0]), np.full(3, 0.2))  # beyond the UAV


def test_previews_place_the_uav_in_free_space():
    from uav_mujoco.env.spawn import free_point_near
    from uav_mujoco.preview import PREVIEW_UAV
    from uav_mujoco.scene.build import build_scene
    from uav_mujoco.scene.config import SceneConfig

    for kind in ("static", "complex"):
        scene = build_scene(SceneConfig(kind=kind, n_movers=4), np.random.default_rng(0))
        point = free_point_near(scene, PREVIEW_UAV)
        occupied = scene.grid.centre_of(np.argwhere(scene.occupied))
        assert np.min(np.linalg.norm(occupied - point, axis=1)) >= 0.5 - 1e-9
        assert np.linalg.norm(point - (0.0, 0.0, 1.0)) < 2.0
