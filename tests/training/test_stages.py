"""Curriculum stages through the CLI: weights carried between stages, the frozen extractor, a killed run
resumed, CLI errors."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("stable_baselines3")

from tiny import TINY  # noqa: E402

from uav_mujoco.agents.factory import ALGORITHM_CLASSES, extractors  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "training" / "run_curriculum.py"


def _run(tmp_path: Path, algorithm: str, *extra: str, video: bool = False) -> subprocess.CompletedProcess:
    cmd = [
        sys.executable,
        str(SCRIPT),
        "--algo",
        algorithm,
        "--stages",
        "perm1,perm2",
        "--steps-per-stage",
        "300",
        "--eval-freq",
        "150",
        "--eval-episodes",
        "2",
        "--no-progress",
        "--no-compare",
        "--run-dir",
        str(tmp_path / "run"),
        *TINY[algorithm],
        *extra,
    ] + ([] if video else ["--no-video"])
    return subprocess.run(cmd, capture_output=True, text=True, timeout=600, cwd=tmp_path)


def _extractor_tensors(path: Path, algorithm: str) -> dict[str, dict[str, "torch.Tensor"]]:
    model = ALGORITHM_CLASSES[algorithm].load(path, device="cpu")
    return {name: {k: v.clone() for k, v in m.state_dict().items()} for name, m in extractors(model).items()}


def _head_tensors(path: Path, algorithm: str) -> dict[str, "torch.Tensor"]:
    model = ALGORITHM_CLASSES[algorithm].load(path, device="cpu")
    return {k: v.clone() for k, v in model.policy.state_dict().items() if "features_extractor" not in k}


@pytest.mark.parametrize("algorithm", ["ppo", "dqn", "ddpg"])
def test_two_stages_transfer_weights_and_freeze_the_extractor(tmp_path, algorithm):
    result = _run(tmp_path, algorithm, "--freeze-extractor", video=algorithm == "ppo")
    assert result.returncode == 0, result.stderr[-3000:]
    folder = tmp_path / "run" / algorithm
    if algorithm == "ppo":  # each stage ends with a short video of the policy
        for stage in ("stage1_perm1", "stage2_perm2"):
            assert (folder / stage / "rollout.mp4").stat().st_size > 1000
    first, second = folder / "stage1_perm1" / "final_model.zip", folder / "stage2_perm2" / "final_model.zip"
    a, b = _extractor_tensors(first, algorithm), _extractor_tensors(second, algorithm)
    online = next(iter(a))
    for copy in a:
        for key, value in a[copy].items():
            if copy.endswith("_target"):
                # target copies only move toward the frozen online weights (hard or soft updates)
                lo = torch.minimum(value, a[copy.removesuffix("_target")][key]) - 1e-6
                hi = torch.maximum(value, a[copy.removesuffix("_target")][key]) + 1e-6
                assert bool(((b[copy][key] >= lo) & (b[copy][key] <= hi)).all()), (copy, key)
            else:  # stage 2 started from stage 1's extractor and left it untouched
                assert torch.equal(b[copy][key], value), (copy, key)
    assert online in ("policy", "q_net", "actor")
    heads_a, heads_b = _head_tensors(first, algorithm), _head_tensors(second, algorithm)
    assert any(not torch.equal(heads_a[k], heads_b[k]) for k in heads_a), "stage 2 trained nothing"
    state = json.loads((folder / "state.json").read_text())
    assert state["done"] == [0, 1]
    rows = (folder / "eval.csv").read_text().splitlines()
    assert rows[0].startswith("algorithm,stage,permutation,timesteps")
    assert {line.split(",")[2] for line in rows[1:]} == {"perm1", "perm2"}
    for metric in ("success_rate", "collision_rate", "mean_path_length", "spl"):
        assert (folder / "plots" / f"{algorithm}_{metric}.png").stat().st_size > 1000
    # one printed line per evaluation row, a summary per stage, the end table; run-level plots and levels
    printed = [line for line in result.stdout.splitlines() if line.startswith(f"{algorithm} perm")]
    evaluations = [line for line in printed if " step " in line]
    assert len(evaluations) == len(rows) - 1, result.stdout
    assert sum(" done (" in line for line in printed) == 2
    assert result.stdout.rstrip().splitlines()[-1].split()[:3] == [algorithm, "2", "perm2"]
    levels = json.loads((tmp_path / "run" / "baselines.json").read_text())
    assert levels["perm1"]["astar"]["success_rate"] == 1.0 and set(levels) == {"perm1", "perm2"}
    assert (tmp_path / "run" / "plots" / "run_success_rate.png").stat().st_size > 1000
    config = json.loads((tmp_path / "run" / "config.json").read_text())
    assert config["presets"][algorithm]["hyperparameters"]["batch_size"] in (32, 64)
    assert "run_curriculum.py" in (tmp_path / "run" / "command.txt").read_text()


def test_without_freezing_stage_two_keeps_training_the_extractor(tmp_path):
    result = _run(tmp_path, "dqn")
    assert result.returncode == 0, result.stderr[-3000:]
    folder = tmp_path / "run" / "dqn"
    a = _extractor_tensors(folder / "stage1_perm1" / "final_model.zip", "dqn")["q_net"]
    b = _extractor_tensors(folder / "stage2_perm2" / "final_model.zip", "dqn")["q_net"]
    assert any(not torch.equal(a[k], b[k]) for k in a)


@pytest.mark.slow
def test_resume_after_kill_does_not_redo_finished_stages(tmp_path):
    run_dir = tmp_path / "run"
    cmd = [
        sys.executable,
        str(SCRIPT),
        "--algo",
        "ppo",
        "--stages",
        "perm1,perm2",
        "--steps-per-stage",
        "2000",
        "--eval-freq",
        "500",
        "--eval-episodes",
        "2",
        "--no-progress",
        "--no-compare",
        "--no-video",
        "--run-dir",
        str(run_dir),
        *TINY["ppo"],
    ]
    proc = subprocess.Popen(cmd, cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    state_file = run_dir / "ppo" / "state.json"
    deadline = time.time() + 1800  # an event bound, generous for a loaded machine
    killed = False
    while time.time() < deadline and proc.poll() is None:
        if state_file.exists():
            state = json.loads(state_file.read_text())
            if state["done"] == [0] and state["current"] == 1 and state["points"]:  # a stage-2 checkpoint
                os.kill(proc.pid, signal.SIGKILL)
                killed = True
                break
        time.sleep(0.2)
    proc.wait(timeout=600)
    assert killed, "the run ended before it could be interrupted"
    stage1 = run_dir / "ppo" / "stage1_perm1" / "final_model.zip"
    stamp = stage1.stat().st_mtime_ns
    rows_before = [r for r in (run_dir / "ppo" / "eval.csv").read_text().splitlines()[1:] if r.split(",")[1] == "1"]
    resumed = subprocess.run(
        [sys.executable, str(SCRIPT), "--resume", str(run_dir), "--no-progress", "--no-video"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert resumed.returncode == 0, resumed.stderr[-3000:]
    assert stage1.stat().st_mtime_ns == stamp  # stage 1 was not trained again
    rows_after = [r for r in (run_dir / "ppo" / "eval.csv").read_text().splitlines()[1:] if r.split(",")[1] == "1"]
    assert rows_after == rows_before
    assert json.loads(state_file.read_text())["done"] == [0, 1]
    model = ALGORITHM_CLASSES["ppo"].load(run_dir / "ppo" / "stage2_perm2" / "final_model.zip", device="cpu")
    assert model.num_timesteps >= 4000  # both stages' budgets, counted across the interruption


@pytest.mark.parametrize(
    "argv,message",
    [
        (["--algo", "sac"], "--algo 'sac' is invalid: choose from ppo, dqn, ddpg or 'all'"),
        (["--stages", "perm1,perm7"], "stage='perm7' is invalid: must be one of perm1"),
        (["--set", "hyperparameters.lerning_rate=1"], "key 'lerning_rate' is invalid: valid keys are"),
        (["--set", "dqn.action_mode=continuous", "--algo", "dqn"], "action_mode='continuous' does not fit dqn"),
        (["--set", "ddpg.action_mode=discrete", "--algo", "ddpg"], "action_mode='discrete' does not fit ddpg"),
        (["--set", "reward=sac"], "reward='sac' is invalid: must be one of dqn, ddpg, ppo"),
        (["--set", "n_envs=0"], "n_envs=0 is invalid"),
        (["--set", "learning_rate"], "use KEY=VALUE"),
        (["--steps-per-stage", "0"], "--steps-per-stage='0' is invalid: give an integer >= 1"),
        (["--start-stage", "9"], "start_stage=9 is invalid: must be in 1..2"),
        (["--advance-threshold", "1.5"], "advance_threshold=1.5 is invalid"),
        (["--torch-threads", "0"], "--torch-threads=0 is invalid: must be 'auto' or an integer >= 1"),
        (["--torch-threads", "two"], "--torch-threads=two is invalid: must be 'auto' or an integer >= 1"),
    ],
)
def test_cli_errors_name_the_valid_values(argv, message, capsys):
    sys.path.insert(0, str(SCRIPT.parent))
    try:
        import run_curriculum
    finally:
        sys.path.pop(0)
    with pytest.raises(SystemExit) as exit_info:
        run_curriculum.main(argv + ["--no-progress"])
    assert exit_info.value.code == 2
    assert message in capsys.readouterr().err
