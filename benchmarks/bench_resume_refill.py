"""What a resume costs an off-policy learner whose replay buffer is not saved: DQN on permutation 1,
uninterrupted versus interrupted half-way and resumed with an empty buffer (same seed and budget).

    python benchmarks/bench_resume_refill.py [--steps 30000] [--out results/benchmarks/resume_refill.json]

Replay buffers are not written with checkpoints: DQN's 100k-transition buffer of uint8 maps is about
0.7 GB per map channel (observations and next observations), too much to write at every evaluation.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import torch  # noqa: E402

from uav_mujoco.cli_help import HelpFormatter  # noqa: E402
from uav_mujoco.training import curriculum  # noqa: E402
from uav_mujoco.training.curriculum import AlgorithmRun  # noqa: E402
from uav_mujoco.training.run_config import RunConfig, resolve_presets  # noqa: E402
from uav_mujoco.training.run_state import load_rows  # noqa: E402


class Interrupt(Exception):
    pass


def run(folder: Path, steps: int, eval_freq: int, interrupt_at: int | None) -> float:
    presets = resolve_presets(("dqn",), {}, {})
    config = RunConfig(
        algorithms=("dqn",),
        stages=("perm1",),
        steps_per_stage=steps,
        eval_freq=eval_freq,
        eval_episodes=20,
        presets=presets,
        record_video=False,
    )
    original = curriculum.StageCallback._on_step

    def on_step(self):
        if interrupt_at is not None and self.model.num_timesteps == interrupt_at + 1:
            raise Interrupt
        return original(self)

    start = time.time()
    curriculum.StageCallback._on_step = on_step
    try:
        AlgorithmRun(config, "dqn", folder).run()
    except Interrupt:
        curriculum.StageCallback._on_step = original
        AlgorithmRun(config, "dqn", folder).run()  # resume: empty replay buffer
    finally:
        curriculum.StageCallback._on_step = original
    return time.time() - start


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=HelpFormatter)
    p.add_argument("--steps", type=int, default=30_000, help="env steps of each run")
    p.add_argument("--eval-freq", type=int, default=5_000, help="env steps between evaluations")
    p.add_argument("--out", type=Path, help="JSON file for the results (none: print only)")
    args = p.parse_args()
    torch.set_num_threads(1)
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        for name, cut in (("uninterrupted", None), ("resumed", args.steps // 2)):
            folder = Path(tmp) / name / "dqn"
            seconds = run(folder, args.steps, args.eval_freq, cut)
            rows = load_rows(folder / "eval.csv")
            out[name] = {
                "seconds": round(seconds, 1),
                "interrupted_at": cut,
                "success": {int(r["timesteps"]): float(r["success_rate"]) for r in rows},
            }
            print(name, out[name], flush=True)
    if args.out:
        args.out.write_text(json.dumps(out, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
