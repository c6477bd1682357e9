"""The torch thread governor (``--torch-threads auto``)."""

from pathlib import Path

import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("stable_baselines3")


ROOT = Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "training" / "run_curriculum.py"


def test_thread_governor_drops_to_one_thread_under_load_and_comes_back():
    from uav_mujoco.training.threads import ThreadGovernor

    now, machine, cpu, applied = [0.0], [0.0], [0.0], []
    governor = ThreadGovernor(
        2, interval=30, clock=lambda: now[0], machine=lambda: machine[0], cpu=lambda: cpu[0],
        apply=applied.append, sleep=lambda s: None,
    )  # fmt: skip
    assert governor.threads == 2 and applied == [2]

    def after(seconds, others, own):
        now[0] += seconds
        cpu[0] += own * seconds
        machine[0] += (others + own) * seconds
        return governor.poll()

    assert after(10, 1.0, 1.0) is None  # not yet time to look
    assert after(25, 0.0, 1.9) is None  # the machine is busy with this process's own threads only
    assert after(30, 1.0, 1.0) == 1 and applied[-1] == 1  # another process keeps a core busy
    assert after(30, 0.5, 1.0) is None  # inside the hysteresis gap: stays at 1
    assert after(30, 0.1, 1.0) == 2 and governor.others == pytest.approx(0.1)
    busy = ThreadGovernor(2, machine=lambda: None, load=lambda: 1.2, cpu=lambda: 0.0, apply=applied.append)
    assert busy.threads == 1  # without /proc/stat the load average stands in
