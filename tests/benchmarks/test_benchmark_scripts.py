"""The benchmark scripts refuse bad input before measuring, and compute what they report."""

import subprocess
import sys
from pathlib import Path

import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("stable_baselines3")


ROOT = Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "training" / "run_curriculum.py"


def test_train_benchmark_refuses_a_bad_set_before_measuring():
    bench = ROOT / "benchmarks" / "bench_train.py"
    out = subprocess.run(
        [sys.executable, str(bench), "--algorithms", "ddpg", "--set", "ddpg.action_mode=bogus"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert out.returncode == 2
    assert "action_mode='bogus' does not fit ddpg: it takes 'continuous' or 'waypoint'" in out.stderr


@pytest.mark.parametrize(
    "argv,message",
    [
        (["--algorithm", "ppo"], "--algorithm 'ppo' is invalid: choose from dqn, ddpg"),
        (["--change", "policy.conv2_padding=3"], "policy.conv2_padding=3 is invalid: must be 0 or 1"),
        (["--rounds", "0"], "--rounds=0 is invalid: must be an integer >= 1"),
        (["--change", "dqn.policy.conv2_padding=3"], "policy.conv2_padding=3 is invalid: must be 0 or 1"),
        (["--set", "ddpg.policy.conv2_padding=0"], "--set ddpg.policy... is invalid here: this run measures dqn"),
        (["--learn", "-1"], "--learn=-1 is invalid: must be >= 1 (env steps a round), or 0"),
    ],
)
def test_update_benchmark_refuses_bad_input_before_building_models(argv, message):
    bench = ROOT / "benchmarks" / "bench_update.py"
    out = subprocess.run([sys.executable, str(bench), *argv], capture_output=True, text=True, timeout=120)
    assert out.returncode == 2
    assert message in out.stderr


def test_train_benchmark_ceilings_follow_from_the_measured_shares():
    import importlib.util

    spec = importlib.util.spec_from_file_location("bench_train", ROOT / "benchmarks" / "bench_train.py")
    assert spec is not None and spec.loader is not None
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    # 150 env steps/s with 75 % of the time in updates and 15 % in env steps: 150 / 0.9 and 150 / 0.75
    caps = bench.ceilings({"rate": 150.0, "update_share": 0.75, "env_share": 0.15})
    assert caps == {"ceiling_free_acting": 166.7, "ceiling_updates": 200.0}
    assert bench.ceilings({"rate": 800.0, "update_share": 0.0, "env_share": 0.4}) == {}


def test_multi_uav_benchmark_prints_a_row_per_count_and_refuses_bad_counts():
    bench = ROOT / "benchmarks" / "bench_multi.py"
    args = ["--uavs", "1,3", "--permutation", "perm1", "--resets", "1", "--steps", "4"]
    out = subprocess.run([sys.executable, str(bench), *args], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    rows = [line for line in out.stdout.splitlines() if line.startswith("| 1 |") or line.startswith("| 3 |")]
    assert len(rows) == 2 and all(float(r.split("|")[5].replace(",", "")) > 0 for r in rows)
    bad = subprocess.run([sys.executable, str(bench), "--uavs", "0"], capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2 and "--uavs counts" in bad.stderr
