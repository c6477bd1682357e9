"""Gradient-step time of an off-policy preset against the same preset with changes, in one process.

    python benchmarks/bench_update.py --algorithm dqn --change policy.conv2_padding=0
    python benchmarks/bench_update.py --algorithm ddpg --permutation perm6 --change hyperparameters.policy_delay=2
    python benchmarks/bench_update.py --algorithm ddpg --learn 400 --set hyperparameters.gradient_steps_continued=0 \
        --change hyperparameters.gradient_steps_continued=2

One model of each (A: the preset with the ``--set`` changes, B: A with the ``--change`` ones) fills its
replay buffer with a short ``learn()`` (``learning_starts`` + 100 env steps), then every round times
``--steps`` gradient steps of A and of B in turn (``model.train(1, batch_size)``). Drift of a shared
machine hits both alike, so the figure to read is the median of the per-round ratios A / B; the medians
of each are printed beside it. DQN and DDPG only (PPO's update is a whole rollout's epochs).
With ``--learn N`` each round times N env steps of ``learn()`` instead (acting, env steps and the updates
of the preset's schedule for that permutation, as ``bench_train.py`` times them) and reports env steps/s,
B / A being B's speed-up.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

from common import continued_stage, report

from uav_mujoco.cli_help import HelpFormatter


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=HelpFormatter)
    p.add_argument("--algorithm", default="dqn", help="dqn or ddpg")
    p.add_argument("--variant", default="tuned", help="paper or tuned")
    p.add_argument("--permutation", default="perm6", help="scene whose maps fill the batches")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="change of A and B (repeatable)")
    p.add_argument("--change", action="append", default=[], metavar="KEY=VALUE", help="change of B only (repeatable)")
    p.add_argument("--rounds", type=int, default=10, help="alternated rounds of A and B (medians are shown)")
    p.add_argument("--steps", type=int, default=8, help="gradient steps of each model per round")
    p.add_argument("--threads", type=int, default=2, help="torch threads")
    p.add_argument(
        "--learn",
        type=int,
        default=0,
        metavar="N",
        help="time N env steps of learn() per model and round (acting, env, updates) instead of gradient steps",
    )
    args = p.parse_args()
    presets = checked_presets(p, args)

    import torch

    from uav_mujoco.agents.factory import build_model, make_vec_env, set_stage_schedule
    from uav_mujoco.training.allocator import tune_malloc

    tune_malloc()
    torch.set_num_threads(args.threads)
    models = {}
    for name, preset in presets.items():
        venv = make_vec_env(args.permutation, preset, seed=0)
        model = build_model(preset, venv, seed=0)
        set_stage_schedule(model, preset, continued=continued_stage(args.permutation))
        model.learn(total_timesteps=preset.hyperparameters.learning_starts + 100)
        models[name] = (model, preset.hyperparameters.batch_size)
    samples: dict[str, list[float]] = {name: [] for name in models}
    for _ in range(args.rounds):
        for name, (model, batch) in models.items():
            start = time.perf_counter()
            if args.learn:
                model.learn(total_timesteps=args.learn, reset_num_timesteps=False)
                samples[name].append(args.learn / (time.perf_counter() - start))
                continue
            for _ in range(args.steps):
                model.train(1, batch)
            samples[name].append(1000.0 * (time.perf_counter() - start) / args.steps)
    a, b = samples["A"], samples["B"]
    if args.learn:
        what = f"learn(), {args.learn} env steps a round"
        rows = {
            "A env steps/s": statistics.median(a),
            "B env steps/s": statistics.median(b),
            "B / A (median of the rounds' ratios)": statistics.median(y / x for x, y in zip(a, b)),
        }
    else:
        what = "gradient step"
        rows = {
            "A ms per gradient step": statistics.median(a),
            "B ms per gradient step": statistics.median(b),
            "A / B (median of the rounds' ratios)": statistics.median(x / y for x, y in zip(a, b)),
        }
    spec = {"algorithm": args.algorithm, "permutation": args.permutation, "set": args.set, "change": args.change}
    print(json.dumps(spec))
    report(f"{what}, {args.algorithm} {args.variant} {args.permutation}, torch threads {args.threads}", rows, "")


def checked_presets(p: argparse.ArgumentParser, args: argparse.Namespace) -> dict:
    """A's and B's presets; a bad algorithm, key or value stops here, before any model is built. Keys
    read as ``run_curriculum.py --set`` reads them (``dqn.hyperparameters.batch_size=128`` or without the
    prefix); a key for another algorithm than the measured one is refused."""
    from uav_mujoco.agents.preset import AgentPreset
    from uav_mujoco.errors import ConfigError

    if args.algorithm not in ("dqn", "ddpg"):
        p.error(f"--algorithm {args.algorithm!r} is invalid: choose from dqn, ddpg (off-policy updates)")
    for flag in ("rounds", "steps", "threads"):
        if getattr(args, flag) < 1:
            p.error(f"--{flag}={getattr(args, flag)} is invalid: must be an integer >= 1")
    if args.learn < 0:
        p.error(f"--learn={args.learn} is invalid: must be >= 1 (env steps a round), or 0 (gradient steps)")
    try:
        a = AgentPreset.load(args.algorithm, args.variant)
        for change in own_changes(args.set, args.algorithm, "set"):
            a = a.with_changes(change)
        b = a
        for change in own_changes(args.change, args.algorithm, "change"):
            b = b.with_changes(change)
    except ConfigError as error:
        p.error(str(error))
    return {"A": a, "B": b}


def own_changes(texts: list[str], algorithm: str, flag: str) -> list[dict]:
    """The assignments as (shared changes, the measured algorithm's changes)."""
    from uav_mujoco.agents.overrides import split_assignments
    from uav_mujoco.errors import ConfigError

    shared, by_algorithm = split_assignments(texts)
    others = [name for name, change in by_algorithm.items() if change and name != algorithm]
    if others:
        raise ConfigError(
            f"--{flag} {others[0]}.{next(iter(by_algorithm[others[0]]))}... is invalid here: this run measures "
            f"{algorithm} (--algorithm); drop the prefix or name {algorithm}"
        )
    return [shared, by_algorithm[algorithm]]


if __name__ == "__main__":
    main()
