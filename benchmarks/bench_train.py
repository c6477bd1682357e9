"""Learner throughput: ``learn()`` env steps/s of PPO, DQN and DDPG where the curriculum trains them.

    python benchmarks/bench_train.py                          # permutations 1, 2, 6; paper and tuned presets
    python benchmarks/bench_train.py --permutations perm6 --variants tuned --algorithms ddpg
    python benchmarks/bench_train.py --contention-only        # torch threads next to a busy process
    python benchmarks/bench_train.py --algorithms ddpg --variants tuned --permutations perm6 \
        --set 'map_channels=["occupancy","visited","revisited"]' --set ddpg.action_mode=waypoint

``--set`` changes the measured presets as ``training/run_curriculum.py --set`` does (a key starting with an
algorithm's name changes that algorithm only), so a recipe's own settings can be timed.

Each figure is the steady rate: a warm-up ``learn()`` (a first PPO rollout and update, the off-policy
``learning_starts`` random steps and a first batch of updates) runs untimed, then a further ``learn()``
of the same model is timed; beside its rate each figure gives the shares of that time spent in the
updates (``train()``) and in the vector env's ``step()`` (resets included). Every measurement runs in a
fresh process with torch at 2 threads and OpenMP's default wait policy (what
``training/run_curriculum.py --torch-threads auto`` uses on a quiet machine), the glibc malloc tuning of
``uav_mujoco.training.allocator`` on. DDPG's tuned preset is measured as committed and with TD3's
delayed actor (``hyperparameters.policy_delay = 2``, target noise 0.2). An off-policy preset's update
schedule is the one its curriculum stage trains with: ``gradient_steps`` on permutation 1 (the first stage,
new weights), ``gradient_steps_continued`` where the preset sets it on every other permutation (stages
started from trained weights; ``uav_mujoco.agents.factory.stage_gradient_steps``).

The contention part times DQN (tuned, permutation 1) with and without another process keeping one core
busy, at 2 threads under several OpenMP wait settings and at 1 thread: what ``--torch-threads auto``
chooses between (``uav_mujoco/training/threads.py``).
"""

from __future__ import annotations

import argparse
import copy
import json
import os
import subprocess
import sys
import time
from typing import Any

from uav_mujoco.cli_help import HelpFormatter

STEPS = {"ppo": 4096, "dqn": 1500, "ddpg": 800}
"""Timed env steps per measurement (after the warm-up); PPO's are rounded to at least two whole rollouts."""


def measure(algorithm: str, variant: str, permutation: str, steps: int, changes: dict) -> dict[str, float]:
    """The timed ``learn()``'s env steps/s, and the shares of its time spent in the updates (``train()``)
    and in the vector env's ``step()`` (resets included); the rest is action selection and SB3's loop."""
    import torch
    from common import continued_stage

    from uav_mujoco.agents.factory import build_model, make_vec_env, set_stage_schedule
    from uav_mujoco.agents.preset import AgentPreset
    from uav_mujoco.training.allocator import tune_malloc

    tune_malloc()
    torch.set_num_threads(int(os.environ.get("BENCH_TORCH_THREADS", "2")))
    preset = AgentPreset.load(algorithm, variant).with_changes(changes)
    venv = make_vec_env(permutation, preset, seed=0)
    model = build_model(preset, venv, seed=0)
    set_stage_schedule(model, preset, continued=continued_stage(permutation))
    hyper: Any = preset.hyperparameters
    if algorithm == "ppo":  # whole rollouts, so that the timed part holds its updates
        warmup = hyper.n_steps * preset.n_envs
        steps = warmup * max(2, round(steps / warmup))
    else:
        warmup = hyper.learning_starts + 200
    model.learn(total_timesteps=warmup)
    spent = {"update": 0.0, "env": 0.0}
    timed(model, "train", spent, "update")
    timed(model.get_env(), "step", spent, "env")  # the object SB3 steps (it may wrap venv)
    start, before = time.perf_counter(), model.num_timesteps
    model.learn(total_timesteps=steps, reset_num_timesteps=False)
    elapsed = time.perf_counter() - start
    venv.close()
    shares = {f"{k}_share": v / elapsed for k, v in spent.items()}
    return {"rate": (model.num_timesteps - before) / elapsed, **shares}


def ceilings(measured: dict[str, float]) -> dict[str, float]:
    """What the measured shares leave room for: the rate if choosing actions and SB3's loop took no time
    (updates and env steps only), and if only the updates took time. A target above the second cannot be
    reached by a faster env or loop, only by cheaper or fewer updates."""
    rate, update, env = measured["rate"], measured["update_share"], measured["env_share"]
    if not 0.0 < update <= 1.0 or not 0.0 <= env <= 1.0:
        return {}  # no timed update (or shares out of range): no ceiling to give
    return {"ceiling_free_acting": round(rate / min(1.0, update + env), 1), "ceiling_updates": round(rate / update, 1)}


def timed(owner: object, method: str, spent: dict[str, float], key: str) -> None:
    """Wrap ``owner.method`` (on the instance) so that its wall time adds up in ``spent[key]``."""
    inner = getattr(owner, method)

    def wrapper(*args, **kwargs):
        start = time.perf_counter()
        try:
            return inner(*args, **kwargs)
        finally:
            spent[key] += time.perf_counter() - start

    setattr(owner, method, wrapper)


def run_one(spec: dict, env: dict | None = None) -> dict[str, float]:  # env values None are removed
    """``measure`` in a fresh process (OpenMP reads its settings at start-up)."""
    command = [sys.executable, __file__, "--one", json.dumps(spec)]
    merged = {**os.environ, **(env or {})}
    merged = {k: v for k, v in merged.items() if v is not None}  # None: unset it
    out = subprocess.run(command, env=merged, capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def busy_process() -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-c", "while True: pass"])


def contention(steps: int, only: str | None = None) -> dict[str, float]:
    spec = {"algorithm": "dqn", "variant": "tuned", "permutation": "perm1", "steps": steps, "changes": {}}
    settings: dict[str, dict] = {
        "2 threads, OpenMP spinning (OMP_WAIT_POLICY=ACTIVE)": {"OMP_WAIT_POLICY": "ACTIVE"},
        "2 threads, OpenMP's default wait": {"OMP_WAIT_POLICY": None, "GOMP_SPINCOUNT": None},
        "2 threads, GOMP_SPINCOUNT=20000": {"OMP_WAIT_POLICY": None, "GOMP_SPINCOUNT": "20000"},
        "2 threads, OMP_WAIT_POLICY=PASSIVE": {"OMP_WAIT_POLICY": "PASSIVE"},
        "1 thread (--torch-threads 1)": {"OMP_WAIT_POLICY": "PASSIVE", "BENCH_TORCH_THREADS": "1"},
    }
    if only:
        settings = {k: v for k, v in settings.items() if any(part in k for part in only.split(","))}
    rows = {}
    for loaded in (False, True):
        load = busy_process() if loaded else None
        try:
            for name, env in settings.items():
                key = f"dqn perm1, {'one core busy' if loaded else 'quiet'}: {name}"
                rows[key] = run_one(spec, env)["rate"]
                print(f"{key}: {rows[key]:.1f} env steps/s", flush=True)
        finally:
            if load is not None:
                load.kill()
    return rows


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=HelpFormatter)
    p.add_argument("--algorithms", default="ppo,dqn,ddpg", help="comma list of algorithms")
    p.add_argument("--permutations", default="perm1,perm2,perm6", help="comma list of permutations")
    p.add_argument("--variants", default="paper,tuned", help="comma list of preset files")
    p.add_argument("--scale", type=float, default=1.0, help="multiply the timed steps per measurement")
    p.add_argument("--contention-only", action="store_true", help="only the thread settings under contention")
    p.add_argument("--no-contention", action="store_true", help="skip the thread settings under contention")
    p.add_argument("--settings", help="contention: comma list of substrings selecting the settings to run")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="preset change (repeatable)")
    p.add_argument("--one", help=argparse.SUPPRESS)
    args = p.parse_args()
    if args.one:
        spec = json.loads(args.one)
        keys = ("algorithm", "variant", "permutation", "steps", "changes")
        print(json.dumps(measure(*(spec[k] for k in keys))))
        return
    changes_of = preset_changes(p, args)
    env: dict = {"OMP_WAIT_POLICY": None, "GOMP_SPINCOUNT": None}
    rows: dict[str, float] = {}
    shares: dict[str, dict[str, float]] = {}
    if not args.contention_only:
        for algorithm in args.algorithms.split(","):
            for variant in args.variants.split(","):
                base = changes_of[algorithm]
                options = [({}, "")]
                if algorithm == "ddpg" and variant == "tuned":
                    td3 = {"policy_delay": 2, "target_policy_noise": 0.2, "target_noise_clip": 0.5}
                    options.append(({"hyperparameters": td3}, " + TD3 policy_delay 2"))
                for changes, label in options:
                    refusal = refused(algorithm, variant, combined(base, changes))
                    if refusal:  # e.g. an option --set turns on that the preset cannot read
                        print(f"{algorithm} {variant}{label}: skipped, {refusal}", flush=True)
                        continue
                    for permutation in args.permutations.split(","):
                        steps = int(STEPS[algorithm] * args.scale)
                        spec = dict(algorithm=algorithm, variant=variant, permutation=permutation, steps=steps)
                        key = f"{algorithm} {variant}{label} {permutation}"
                        measured = run_one({**spec, "changes": combined(base, changes)}, env)
                        rows[key] = measured["rate"]
                        shares[key] = {k: round(v, 3) for k, v in measured.items() if k != "rate"}
                        caps = ceilings(measured)
                        shares[key].update(caps)
                        update, stepping = 100 * measured["update_share"], 100 * measured["env_share"]
                        split = f"updates {update:.0f} %, env {stepping:.0f} %"
                        if caps:
                            split += (
                                f"; at most {caps['ceiling_free_acting']:.0f} with acting free, "
                                f"{caps['ceiling_updates']:.0f} with the updates alone"
                            )
                        print(f"{key}: {rows[key]:.1f} env steps/s ({split})", flush=True)
    if not args.no_contention:
        rows.update(contention(int(STEPS["dqn"] * args.scale), args.settings))
    results = {k: round(v, 1) for k, v in rows.items()}
    summary = {"benchmark": "train", "unit": "env steps/s", "sets": args.set, "results": results, "time_shares": shares}
    print(json.dumps(summary))


def refused(algorithm: str, variant: str, changes: dict) -> str:
    """Why the preset with ``changes`` is invalid ('' when it is valid)."""
    from uav_mujoco.agents.preset import AgentPreset
    from uav_mujoco.errors import ConfigError

    try:
        AgentPreset.load(algorithm, variant).with_changes(changes)
    except ConfigError as error:
        return str(error)
    return ""


def combined(*changes: dict) -> dict:
    from uav_mujoco.agents.overrides import deep_update

    out: dict = {}
    for change in changes:
        deep_update(out, copy.deepcopy(change))  # deep_update keeps references to the tables it adds
    return out


def preset_changes(p: argparse.ArgumentParser, args: argparse.Namespace) -> dict[str, dict]:
    """Each algorithm's ``--set`` changes, checked against every measured preset before anything runs."""
    from uav_mujoco.agents.overrides import split_assignments
    from uav_mujoco.agents.preset import ALGORITHMS
    from uav_mujoco.errors import ConfigError

    try:
        changes_all, by_algorithm = split_assignments(args.set)
    except ConfigError as error:
        p.error(str(error))
    changes = {a: combined(changes_all, by_algorithm[a]) for a in ALGORITHMS}
    for algorithm in args.algorithms.split(","):
        if algorithm not in ALGORITHMS:
            p.error(f"--algorithms {algorithm!r} is invalid: choose from {', '.join(ALGORITHMS)}")
        for variant in args.variants.split(","):
            refusal = refused(algorithm, variant, changes[algorithm])
            if refusal:
                p.error(refusal)
    return changes


if __name__ == "__main__":
    main()
