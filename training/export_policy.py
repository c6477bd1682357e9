"""Copy a trained stage model out of a run folder into a policy folder (model, statistics, policy.json).

    python training/export_policy.py runs/X --algo dqn --out results/policies/dqn          # last stage
    python training/export_policy.py runs/X --algo dqn --stage 2 --which best --out my_policy/

The policy folder loads with ``training/evaluate.py --model FOLDER`` and ``training/record.py``.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from uav_mujoco.cli_help import HelpFormatter

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))


def _init_from_record(source: str) -> dict:
    """The ``init_from`` entry of a policy.json: the source model's path and how it was trained, from its
    policy.json or its run folder (command, stages, and its own source, recursively)."""
    from uav_mujoco.agents.loading import POLICY_FILE, run_folder_of

    path = Path(source)
    record: dict = {"path": source}
    policy = (path if path.is_dir() else path.parent) / POLICY_FILE
    if policy.exists():
        recorded = json.loads(policy.read_text())
        return record | {k: recorded[k] for k in ("trained_by", "stages", "timesteps", "init_from") if k in recorded}
    run = run_folder_of(path)
    if run is not None and (run / "command.txt").exists():
        config = json.loads((run / "config.json").read_text())
        record |= {"trained_by": (run / "command.txt").read_text().strip(), "stages": config.get("stages")}
        if config.get("init_from"):
            record["init_from"] = _init_from_record(config["init_from"])
    return record


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=HelpFormatter)
    p.add_argument("run", type=Path, help="a run folder of training/run_curriculum.py")
    p.add_argument("--algo", required=True, choices=("ppo", "dqn", "ddpg"), help="which algorithm of the run")
    p.add_argument("--stage", type=int, help="1-based stage (default: the last finished one)")
    p.add_argument("--which", choices=("final", "best"), default="final", help="the stage's final or best model")
    p.add_argument("--out", type=Path, required=True, help="policy folder to write (model.zip, policy.json)")
    args = p.parse_args(argv)
    config_path = args.run / "config.json"
    if not config_path.exists():
        p.error(f"{args.run} is not a run folder: it holds no config.json")
    config = json.loads(config_path.read_text())
    if args.algo not in config["algorithms"]:
        p.error(f"--algo {args.algo!r} is invalid: this run trained {', '.join(config['algorithms'])}")
    state = json.loads((args.run / args.algo / "state.json").read_text())
    done = sorted(state.get("done", []))
    if not done:
        p.error(f"{args.run}/{args.algo} has no finished stage yet")
    k = (args.stage - 1) if args.stage else done[-1]
    if k not in done:
        p.error(f"--stage {args.stage} is invalid: finished stages are {', '.join(str(d + 1) for d in done)}")
    permutation = config["stages"][k]
    model = args.run / args.algo / f"stage{k + 1}_{permutation}" / f"{args.which}_model.zip"
    preset = config["presets"][args.algo]
    command = (args.run / "command.txt").read_text().strip() if (args.run / "command.txt").exists() else ""
    from uav_mujoco.agents.loading import export_policy, load_model
    from uav_mujoco.agents.preset import AgentPreset

    meta = {
        "algorithm": args.algo,
        "stage": k + 1,
        "permutation": permutation,
        "which": args.which,
        "stages": config["stages"],
        "preset": AgentPreset.from_dict(preset, f"{args.run}/config.json presets.{args.algo}").to_dict(),
        "trained_by": command,
        "timesteps": None,
    }
    meta["timesteps"] = int(load_model(model, args.algo).model.num_timesteps)
    if config.get("init_from"):  # the run continued a saved model: keep how that one was trained
        meta["init_from"] = _init_from_record(config["init_from"])
    print(export_policy(model, args.out, meta))
    return 0


if __name__ == "__main__":
    sys.exit(main())
