"""Sweeps: the sweep file's checks, a tiny sweep through a local Ray, an interrupted sweep resumed."""

from __future__ import annotations

import importlib.util
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from uav_mujoco.errors import ConfigError
from uav_mujoco.training.sweep_config import SweepConfig, load_sweep, sweep_from_dict
from uav_mujoco.training.sweep_report import bootstrap_ci, iqm

ROOT = Path(__file__).resolve().parents[2]
SWEEP = ROOT / "training" / "sweep.py"
TINY = ROOT / "sweeps" / "tiny.toml"


@pytest.mark.parametrize(
    "change, message",
    [
        (
            {"algorithms": ["ppo", "sac"]},
            "sweep algorithms=['ppo', 'sac'] is invalid: 'sac' is not one of ppo, dqn, ddpg",
        ),
        ({"seeds": [0, 0]}, "sweep seeds=[0, 0] is invalid: must not repeat"),
        ({"seeds": [-1]}, "sweep seeds=[-1] is invalid: must be a non-empty list of integers >= 0"),
        ({"stages": ["perm9"]}, "'perm9' is not one of perm1"),
        ({"stages": ["perm1", "perm2+perm9"]}, r"'perm2\+perm9' is not one of perm1, .*, or several joined with '\+'"),
        ({"presets": ["fast"]}, "'fast' is not one of paper, tuned"),
        ({"steps_per_stage": 0}, "sweep steps_per_stage=0 is invalid: must be an integer >= 1"),
        ({"advance_threshold": 1.5}, "sweep advance_threshold=1.5 is invalid"),
        ({"overrides": {"x": ["no equals sign"]}}, "--set 'no equals sign' is invalid: use KEY=VALUE"),
        ({"sed": [1]}, "sweep sed=[1] is invalid: unknown field; valid fields are name, algorithms"),
        ({"name": "a b"}, "sweep name='a b' is invalid"),
    ],
)
def test_bad_sweep_files_are_refused_with_the_field_named(change, message):
    data = {"name": "t", "algorithms": ["dqn"], "seeds": [0, 1]} | change
    with pytest.raises(
        ConfigError, match=message.replace("[", r"\[").replace("]", r"\]").replace("(", r"\(").replace(")", r"\)")
    ):
        sweep_from_dict(data)


def test_a_sweep_may_name_mixture_stages():
    sweep = sweep_from_dict({"name": "t", "algorithms": ["dqn"], "seeds": [0], "stages": ["perm1", "perm2+perm6"]})
    assert tuple(sweep.stages) == ("perm1", "perm2+perm6")


def test_missing_fields_and_files_are_named(tmp_path):
    with pytest.raises(ConfigError, match="sweep field 'seeds' is missing"):
        sweep_from_dict({"name": "t", "algorithms": ["dqn"]})
    with pytest.raises(ConfigError, match="does not exist"):
        load_sweep(tmp_path / "none.toml")
    (tmp_path / "bad.toml").write_text("name = ")
    with pytest.raises(ConfigError, match="is not valid TOML"):
        load_sweep(tmp_path / "bad.toml")


def test_the_grid_and_each_trials_command():
    sweep = SweepConfig(name="t", algorithms=("ppo", "dqn"), seeds=(0, 1, 2), overrides={"a": (), "b": ("x.y=1",)})
    trials = sweep.trials()
    assert len(trials) == 2 * 3 * 2 and len({t.name for t in trials}) == 12
    args = sweep.command(trials[-1], Path("/r"))
    assert args[:6] == ["--algo", "dqn", "--preset", "tuned", "--seed", "2"] and args[-2:] == ["--set", "x.y=1"]
    assert load_sweep(ROOT / "sweeps" / "three_seeds.toml").trials()[0].name == "ppo-tuned-visited-s0"


def test_bootstrap_interval_and_interquartile_mean():
    lo, hi = bootstrap_ci([0.8, 0.9, 1.0])
    assert 0.8 <= lo < 0.9 < hi <= 1.0
    assert bootstrap_ci([0.5]) == (0.5, 0.5)
    assert iqm([0.0, 0.5, 0.6, 0.7, 1.0]) == pytest.approx(np.mean([0.5, 0.6, 0.7]))  # a quarter of 5 rounds to 1
    assert iqm([0, 1, 2, 3, 4, 5, 6, 7]) == pytest.approx(3.5)


needs_ray = pytest.mark.skipif(
    importlib.util.find_spec("ray") is None, reason="the sweep extra (pip install -e '.[sweep]')"
)


def _sweep(*args: str, **kwargs) -> subprocess.Popen:
    env = dict(os.environ, RAY_USAGE_STATS_ENABLED="0")
    return subprocess.Popen(
        [sys.executable, str(SWEEP), *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        env=env,
        start_new_session=True,
        **kwargs,
    )


@pytest.mark.slow
@needs_ray
def test_a_tiny_sweep_runs_through_ray_and_writes_the_report(tmp_path):
    folder = tmp_path / "sweep"
    proc = _sweep(str(TINY), "--out", str(folder))
    out, _ = proc.communicate(timeout=900)
    assert proc.returncode == 0, out[-3000:]
    for seed in (0, 1):
        run = folder / "trials" / f"dqn-tuned-small-s{seed}"
        assert json.loads((run / "config.json").read_text())["seed"] == seed
        assert (run / "dqn" / "eval.csv").read_text().count("\n") >= 3  # header + evaluations
    report = json.loads((folder / "report.json").read_text())
    assert report["finished"] == 2 and report["entries"][0]["seeds"] == 2
    assert "| dqn | tuned | small | perm1 | 2 |" in (folder / "report.md").read_text()
    assert (folder / "curves_success_rate.png").stat().st_size > 1000
    again = _sweep(str(TINY), "--out", str(folder))
    out, _ = again.communicate(timeout=120)
    assert again.returncode == 2 and f"continue it with --resume {folder}" in out


@pytest.mark.slow
@needs_ray
def test_an_interrupted_sweep_resumes_without_redoing_finished_trials(tmp_path):
    folder = tmp_path / "sweep"
    proc = _sweep(str(TINY), "--out", str(folder), "--max-concurrent", "1")
    first = None
    deadline = time.time() + 900
    while time.time() < deadline and first is None:
        done = sorted((folder / "trials").glob("*/summary.json")) if (folder / "trials").exists() else []
        first = done[0].parent if done else None
        time.sleep(1)
    assert first is not None, "no trial finished"
    os.killpg(proc.pid, signal.SIGKILL)  # the driver and its local Ray, mid-sweep
    proc.wait()
    kept = (first / "dqn" / "eval.csv").read_text()
    resumed = _sweep("--resume", str(folder))
    out, _ = resumed.communicate(timeout=900)
    assert resumed.returncode == 0, out[-3000:]
    assert (first / "dqn" / "eval.csv").read_text() == kept  # the finished trial was not run again
    report = json.loads((folder / "report.json").read_text())
    assert report["finished"] == 2 and not report["unfinished"]
