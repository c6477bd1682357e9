"""Trainer reliability: exact resume after interruptions anywhere, corruption, flag conflicts, unique folders.

Interruptions are injected in-process (an exception raised at a chosen moment leaves on disk exactly what a
kill there would, since every file is written atomically), so these tests wait on events, not on time.
"""

from __future__ import annotations

import json
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from uav_mujoco.training import run_state  # noqa: E402
from uav_mujoco.training.curriculum import AlgorithmRun  # noqa: E402
from uav_mujoco.training.run_config import RunConfig, resolve_presets  # noqa: E402
from uav_mujoco.training.run_state import RunFolderError  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "training" / "run_curriculum.py"
TINY_DQN = {"hyperparameters": {"learning_starts": 50, "batch_size": 16, "buffer_size": 2000}}


class Interrupt(Exception):
    """Stands for a kill -9 at the moment it is raised."""


def _config(**changes) -> RunConfig:
    presets = resolve_presets(("dqn",), {}, {"dqn": TINY_DQN})
    base = dict(
        algorithms=("dqn",),
        stages=("perm1", "perm2"),
        steps_per_stage=600,
        eval_freq=200,
        eval_episodes=2,
        presets=presets,
        record_video=False,
    )
    base.update(changes)
    return RunConfig(**base)


def _steps(folder: Path) -> list[tuple[int, int]]:
    rows = run_state.load_rows(folder / "eval.csv")
    return [(int(r["stage"]), int(r["timesteps"])) for r in rows]


def _run(config, folder) -> None:
    AlgorithmRun(config, "dqn", folder).run()


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    folder = tmp_path_factory.mktemp("reference") / "dqn"
    _run(_config(), folder)
    return folder


def test_uninterrupted_run_evaluates_each_step_once(reference):
    assert _steps(reference) == [(1, 200), (1, 400), (1, 600), (2, 800), (2, 1000), (2, 1200)]
    state = json.loads((reference / "state.json").read_text())
    assert state["done"] == [0, 1] and state["wall_time"] > 0 and set(state["best"]) == {"0", "1"}


# where an interruption lands: (function patched, which call of it raises, before or after the original)
KILL_POINTS = [
    ("record", "before"),  # during an evaluation, before its checkpoint
    ("write_rows", "before"),  # after the checkpoint, before the rows
    ("_commit", "before"),  # after the rows, before state.json
    ("_commit", "after"),  # just after a commit
    ("on_step", "before"),  # during learning, between evaluations
]


def _interrupt(monkeypatch, where: str, when: str, nth: int) -> None:
    calls = {"n": 0}
    if where == "write_rows":
        target, name = run_state, "write_rows"
    elif where == "on_step":
        from uav_mujoco.training import curriculum

        target, name = curriculum.StageCallback, "_on_step"
    else:
        target, name = run_state.Progress, where
    original = getattr(target, name)

    def patched(*args, **kwargs):
        calls["n"] += 1
        if calls["n"] == nth and when == "before":
            raise Interrupt(f"{where} #{nth}")
        out = original(*args, **kwargs)
        if calls["n"] == nth and when == "after":
            raise Interrupt(f"{where} #{nth}")
        return out

    monkeypatch.setattr(target, name, patched)


@pytest.mark.slow
def test_resume_after_interruptions_at_random_points_matches_an_uninterrupted_run(tmp_path, reference, monkeypatch):
    rng = np.random.default_rng(0)
    folder = tmp_path / "dqn"
    interruptions = 0
    for attempt in range(40):
        where, when = KILL_POINTS[attempt % len(KILL_POINTS)]
        limit = 600 if where == "on_step" else 4
        with monkeypatch.context() as m:
            _interrupt(m, where, when, int(rng.integers(1, limit)))
            try:
                _run(_config(), folder)
                break
            except Interrupt:
                interruptions += 1
                state = json.loads((folder / "state.json").read_text())
                assert state["rows"] == len(run_state.load_rows(folder / "eval.csv")) or where != "_commit"
    assert interruptions >= 5
    assert _steps(folder) == _steps(reference)
    state = json.loads((folder / "state.json").read_text())
    assert state["done"] == [0, 1]
    for k in ("1", "0"):
        assert (folder / f"stage{int(k) + 1}_{'perm1' if k == '0' else 'perm2'}" / "best_model.zip").exists()


def test_best_score_and_wall_time_persist_across_a_resume(tmp_path, monkeypatch):
    folder = tmp_path / "dqn"
    with monkeypatch.context() as m:
        _interrupt(m, "record", "before", 3)  # killed in the third evaluation
        with pytest.raises(Interrupt):
            _run(_config(), folder)
    state = json.loads((folder / "state.json").read_text())
    best_before, wall_before = dict(state["best"]), state["wall_time"]
    assert state["rows"] == 2 and wall_before > 0
    _run(_config(), folder)
    rows = run_state.load_rows(folder / "eval.csv")
    walls = [float(r["wall_time"]) for r in rows]
    assert walls == sorted(walls) and walls[2] >= wall_before  # time counts on across processes
    final = json.loads((folder / "state.json").read_text())
    assert final["best"]["0"] >= best_before["0"]


def _killed_after_two_checkpoints(tmp_path, monkeypatch) -> Path:
    """A run folder interrupted in stage 1 after its evaluations (and checkpoints) at 200 and 400 steps."""
    folder = tmp_path / "dqn"
    with monkeypatch.context() as m:
        _interrupt(m, "on_step", "before", 560)
        with pytest.raises(Interrupt):
            _run(_config(), folder)
    return folder


def test_a_truncated_latest_checkpoint_falls_back_to_the_previous_one(tmp_path, monkeypatch, reference):
    folder = _killed_after_two_checkpoints(tmp_path, monkeypatch)
    state = json.loads((folder / "state.json").read_text())
    assert [p["timesteps"] for p in state["points"]] == [200, 400]
    latest = folder / "checkpoints" / state["points"][-1]["checkpoint"]
    latest.write_bytes(latest.read_bytes()[:100])
    with pytest.warns(RuntimeWarning, match=f"checkpoint {latest} is unreadable"):
        _run(_config(), folder)
    assert _steps(folder) == _steps(reference)


def test_missing_state_with_evaluations_is_a_clear_error(tmp_path, monkeypatch):
    folder = tmp_path / "dqn"
    with monkeypatch.context() as m:
        _interrupt(m, "record", "before", 2)
        with pytest.raises(Interrupt):
            _run(_config(), folder)
    (folder / "state.json").unlink()
    with pytest.raises(RunFolderError, match="no state.json, so where the run stopped is unknown"):
        _run(_config(), folder)


def _cli(*args: str, cwd: Path, timeout: int = 900) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, str(SCRIPT), *args], capture_output=True, text=True, cwd=cwd, timeout=timeout
    )


TINY_ARGS = [
    "--algo",
    "dqn",
    "--stages",
    "perm1",
    "--steps-per-stage",
    "200",
    "--eval-freq",
    "100",
    "--eval-episodes",
    "1",
    "--no-progress",
    "--no-compare",
    "--no-video",
    "--set",
    "dqn.hyperparameters.learning_starts=50",
    "--set",
    "dqn.hyperparameters.buffer_size=1000",
    "--set",
    "dqn.hyperparameters.batch_size=16",
]


def test_cli_refuses_resume_flags_that_contradict_the_run_and_bad_config(tmp_path):
    run = tmp_path / "run"
    done = _cli(*TINY_ARGS, "--run-dir", str(run), cwd=tmp_path)
    assert done.returncode == 0, done.stderr[-2000:]
    refused = _cli("--resume", str(run), "--algo", "ppo", "--stages", "perm5", "--steps-per-stage", "99", cwd=tmp_path)
    assert refused.returncode == 2
    assert "--algo (stored: ('dqn',))" in refused.stderr and "--stages (stored: ('perm1',))" in refused.stderr
    assert "--steps-per-stage (stored: 200)" in refused.stderr and "Traceback" not in refused.stderr
    same = _cli("--resume", str(run), "--algo", "dqn", "--no-progress", cwd=tmp_path)
    assert same.returncode == 0 and "complete" in same.stdout
    existing = _cli(*TINY_ARGS, "--run-dir", str(run), cwd=tmp_path)
    assert existing.returncode == 2 and "exists and is not empty: continue it with --resume" in existing.stderr
    config = run / "config.json"
    config.write_text(config.read_text()[:40])
    broken = _cli("--resume", str(run), cwd=tmp_path)
    assert broken.returncode == 2 and "config.json is unreadable" in broken.stderr
    assert "Traceback" not in broken.stderr


@pytest.mark.slow
def test_two_trainers_started_at_once_get_their_own_folders(tmp_path):
    procs = [
        subprocess.Popen(
            [sys.executable, str(SCRIPT), *TINY_ARGS],
            cwd=tmp_path,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for _ in range(2)
    ]
    outs = [p.communicate(timeout=900) for p in procs]
    assert all(p.returncode == 0 for p in procs), [o[1][-1500:] for o in outs]
    folders = sorted(path for path in (tmp_path / "runs").iterdir())
    assert len(folders) == 2
    for folder in folders:
        assert len(run_state.load_rows(folder / "dqn" / "eval.csv")) == 2
        assert json.loads((folder / "config.json").read_text())["algorithms"] == ["dqn"]


def test_state_file_round_trip_and_version_check(tmp_path):
    state = run_state.RunState(done=[0], points=[run_state.Point("stage2_100.zip", 100, 3, {"1": 0.5}, 2.0, 200)])
    again = run_state.RunState.from_json(state.to_json(), tmp_path / "state.json")
    assert again == state
    with pytest.raises(RunFolderError, match="state version 1"):
        run_state.RunState.from_json(json.dumps({"version": 1}), tmp_path / "state.json")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(RunFolderError, match="unreadable"):
            run_state.RunState.from_json("{", tmp_path / "state.json")


def test_a_stage_whose_checkpoints_are_all_unreadable_restarts_and_stays_resumable(tmp_path, monkeypatch, reference):
    folder = _killed_after_two_checkpoints(tmp_path, monkeypatch)
    for point in json.loads((folder / "state.json").read_text())["points"]:
        path = folder / "checkpoints" / point["checkpoint"]
        path.write_bytes(path.read_bytes()[:100])
    with monkeypatch.context() as m:
        _interrupt(m, "on_step", "before", 20)  # killed again soon after the stage restarted
        with pytest.warns(RuntimeWarning, match="no readable checkpoint for stage 1"), pytest.raises(Interrupt):
            _run(_config(), folder)
    state = json.loads((folder / "state.json").read_text())
    assert state["rows"] == len(run_state.load_rows(folder / "eval.csv")) == 0
    _run(_config(), folder)  # resumes without a RunFolderError
    assert _steps(folder) == _steps(reference)


def test_later_stages_train_with_the_continued_schedule_also_after_a_resume(tmp_path, monkeypatch):
    """``hyperparameters.gradient_steps_continued``: the first stage (new weights) keeps ``gradient_steps``,
    a stage carried from trained weights takes the other count, and a resume inside it keeps it."""
    from uav_mujoco.agents.factory import ALGORITHM_CLASSES

    tiny = {"hyperparameters": {**TINY_DQN["hyperparameters"], "gradient_steps_continued": 3}}
    config = _config(presets=resolve_presets(("dqn",), {}, {"dqn": tiny}))

    def updates(folder: Path) -> tuple[int, ...]:
        stages = ("stage1_perm1", "stage2_perm2")
        models = [ALGORITHM_CLASSES["dqn"].load(folder / stage / "final_model.zip") for stage in stages]
        return tuple(x for m in models for x in (m.gradient_steps, m._n_updates))

    _run(config, tmp_path / "whole")
    # train_freq 4: stage 1 trains at steps 52..600 (after learning_starts 50), 138 times once each;
    # stage 2 at 604..1200, 150 times three each
    assert updates(tmp_path / "whole") == (1, 138, 3, 138 + 450)
    _interrupt(monkeypatch, "on_step", "before", 900)  # inside stage 2, after its first checkpoint
    with pytest.raises(Interrupt):
        _run(config, tmp_path / "resumed")
    monkeypatch.undo()
    _run(config, tmp_path / "resumed")
    # the checkpoint at stage step 200 (step 800) is written inside the rollout that ends there, before
    # that rollout's update, so the resumed run trains 149 times in stage 2, each time three steps
    assert updates(tmp_path / "resumed") == (1, 138, 3, 138 + 3 * 149)
