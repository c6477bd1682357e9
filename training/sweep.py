"""Sweeps of curriculum runs on Ray Tune: algorithms x presets x overrides x seeds, resumable, with a report.

    python training/sweep.py sweeps/three_seeds.toml                    # a local Ray, one trial per core
    python training/sweep.py sweeps/three_seeds.toml --address auto     # an existing Ray cluster
    python training/sweep.py --resume runs/sweeps/three_seeds           # after Ctrl-C or a crash

Each trial is one ordinary ``training/run_curriculum.py`` run in SWEEP/trials/<algo>-<preset>-<override>-s<seed>/
(inspect, evaluate, record or resume it alone); its output goes to SWEEP/logs/<trial>.log. Ray Tune keeps
its experiment state in SWEEP/tune/. A resumed sweep restores Tune's experiment (finished trials are kept,
not rerun) and each unfinished trial continues its own run folder with ``--resume``. At the end the
multi-seed report is written into SWEEP (see ``training/sweep_report.py``). Needs the sweep extra:
``pip install -e ".[train,sweep]"``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

from uav_mujoco.cli_help import HelpFormatter

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))
SCRIPT = ROOT / "training" / "run_curriculum.py"
TUNE_NAME = "tune"


def final_metrics(run_dir: Path, algorithm: str) -> dict[str, float]:
    """The last evaluation of each stage of a finished trial, flattened for Tune (``<perm>/<metric>``)."""
    summary = json.loads((run_dir / "summary.json").read_text())[algorithm]
    out: dict[str, float] = {}
    for stage in summary.values():
        final = stage["final"]
        for key in ("success_rate", "collision_rate", "spl"):
            out[f"{final['permutation']}/{key}"] = float(final[key])
    out["final_success_rate"] = float(list(summary.values())[-1]["final"]["success_rate"])
    return out


def run_trial(config: dict) -> None:
    """Tune's trainable: one curriculum run in its own folder (continued with --resume when it exists)."""
    from ray import tune

    trial, sweep_dir = config["trial"], Path(config["sweep_dir"])
    run_dir = Path(trial["run_dir"])
    if (run_dir / "config.json").exists():
        args = ["--resume", str(run_dir), "--no-progress", "--no-video", "--torch-threads", "1"]
    else:
        args = trial["args"]
    log = sweep_dir / "logs" / f"{trial['name']}.log"
    log.parent.mkdir(parents=True, exist_ok=True)
    env = dict(os.environ, OMP_NUM_THREADS="1", OMP_WAIT_POLICY="PASSIVE")
    with open(log, "a") as out:
        code = subprocess.run(
            [sys.executable, str(SCRIPT), *args], stdout=out, stderr=subprocess.STDOUT, env=env, cwd=ROOT
        ).returncode
    if code != 0:
        raise RuntimeError(f"trial {trial['name']} failed (exit {code}); its output is in {log}")
    tune.report(final_metrics(run_dir, trial["algorithm"]))


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="sweep.py", description=__doc__, formatter_class=HelpFormatter)
    p.add_argument("sweep", nargs="?", type=Path, help="a sweep TOML file (see uav_mujoco/training/sweep_config.py)")
    p.add_argument("--out", type=Path, help="sweep folder (default: runs/sweeps/<name>)")
    p.add_argument("--resume", type=Path, metavar="SWEEP", help="continue the sweep in this folder")
    p.add_argument("--address", help="an existing Ray cluster (e.g. 'auto'); default: start a local Ray")
    p.add_argument("--max-concurrent", type=int, help="trials at once (default: the file's, else one per CPU)")
    return p


def _load(p: argparse.ArgumentParser, args: argparse.Namespace):
    from uav_mujoco.errors import ConfigError
    from uav_mujoco.training.sweep_config import load_sweep, sweep_from_dict

    try:
        if args.resume is not None:
            if args.sweep is not None or args.out is not None:
                p.error("--resume takes the sweep folder alone: its sweep.json holds the sweep")
            stored = args.resume / "sweep.json"
            if not stored.exists():
                p.error(f"--resume {args.resume}: no sweep.json there, so it is not a sweep folder")
            return sweep_from_dict(json.loads(stored.read_text())), args.resume
        if args.sweep is None:
            p.error("give a sweep TOML file, or --resume SWEEP_FOLDER")
        sweep = load_sweep(args.sweep)
    except ConfigError as error:
        p.error(str(error))
    folder = args.out or ROOT / "runs" / "sweeps" / sweep.name
    if (folder / "sweep.json").exists():
        p.error(f"{folder} already holds a sweep: continue it with --resume {folder}, or pass another --out")
    return sweep, folder


def main(argv: list[str] | None = None) -> int:
    p = parser()
    args = p.parse_args(argv)
    if args.max_concurrent is not None and args.max_concurrent < 1:
        p.error(f"--max-concurrent={args.max_concurrent} is invalid: must be >= 1")
    sweep, folder = _load(p, args)
    folder = folder.resolve()
    try:
        import ray
        from ray import tune
    except ImportError:
        p.error('Ray Tune is not installed: pip install -e ".[train,sweep]"')
    from uav_mujoco.atomic import write_bytes_atomic

    folder.mkdir(parents=True, exist_ok=True)
    if args.resume is None:
        write_bytes_atomic(folder / "sweep.json", json.dumps(sweep.to_dict(), indent=2).encode())
    trials = [
        {
            "name": t.name,
            "algorithm": t.algorithm,
            "run_dir": str(t.run_dir(folder)),
            "args": sweep.command(t, t.run_dir(folder)),
        }
        for t in sweep.trials()
    ]
    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
    # Ray starts its workers at niceness 15; the trials are the sweep's real work, so they run at the
    # ordinary priority (a local Ray only; a cluster keeps its own setting)
    os.environ.setdefault("RAY_worker_niceness", "0")
    ray.init(address=args.address, include_dashboard=False, log_to_driver=False, configure_logging=False)
    concurrent = args.max_concurrent or sweep.max_concurrent or max(1, int(ray.cluster_resources().get("CPU", 1)))
    trainable = tune.with_resources(run_trial, {"cpu": 1})
    experiment = folder / TUNE_NAME
    if args.resume is not None and tune.Tuner.can_restore(str(experiment)):
        tuner = tune.Tuner.restore(str(experiment), trainable, resume_unfinished=True, resume_errored=True)
    else:
        tuner = tune.Tuner(
            trainable,
            param_space={"trial": tune.grid_search(trials), "sweep_dir": str(folder)},
            tune_config=tune.TuneConfig(max_concurrent_trials=concurrent),
            run_config=tune.RunConfig(
                name=TUNE_NAME, storage_path=str(folder), verbose=1, failure_config=tune.FailureConfig(max_failures=1)
            ),
        )
    print(f"sweep {sweep.name}: {len(trials)} trials, {concurrent} at once, folder {folder}", flush=True)
    results = tuner.fit()
    ray.shutdown()
    failed = [r for r in results if r.error is not None]
    from uav_mujoco.training.sweep_report import write_report

    print(write_report(folder), flush=True)
    if failed:
        print(f"{len(failed)} trial(s) failed; see {folder}/logs; continue with --resume {folder}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
