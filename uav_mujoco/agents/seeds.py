"""The seed protocol: three disjoint ranges of episode seeds, each with one use.

- **training** ``[0, 1,000,000)``: a run's ``seed`` and the seeds derived from it (each stage's envs
  start at ``seed + STAGE_SEED_STRIDE * k``, parallel env ``i`` at ``+ ENV_SEED_STRIDE * i``); a run's
  ``seed`` itself must be below ``MAX_RUN_SEED`` so that every derived seed stays in the range.
- **validation** ``[1,000,000, 50,000,000)``: everything used to choose — the trainer's periodic
  evaluations (episodes ``1,000,000 + i``), and every comparison of settings, checkpoints or policies
  (``evaluate.py --split validation``: episodes ``5,000,000 + i``).
- **test** ``[50,000,000, 100,000,000)``: used only to report the committed policies, once, never to
  choose (``evaluate.py --split test``: episodes ``50,000,000 + i``).

Episode ``i`` of a split is seed ``start + i``: every policy evaluated on a split flies the same episodes.
"""

from __future__ import annotations

from uav_mujoco.errors import ConfigError

TRAINING = range(0, 1_000_000)
VALIDATION = range(1_000_000, 50_000_000)
TEST = range(50_000_000, 100_000_000)

TRAINER_EVAL_START = 1_000_000
"""The trainer's periodic evaluations: episodes ``TRAINER_EVAL_START + i`` (validation)."""
SPLIT_START = {"validation": 5_000_000, "test": 50_000_000}
"""First episode seed of ``evaluate.py --split NAME``."""
SPLITS = tuple(SPLIT_START)

STAGE_SEED_STRIDE = 7919
"""Seed step between curriculum stages (a prime, so that stage streams never line up with env streams)."""
ENV_SEED_STRIDE = 1000
"""Seed step between the parallel envs of one stage."""
MAX_RUN_SEED = 100_000
"""A run's seed stays below this: with 100 stages and 16 envs its derived seeds stay in ``TRAINING``."""


def split_start(split: str) -> int:
    """First episode seed of a named split; ConfigError lists the names."""
    if split not in SPLIT_START:
        raise ConfigError(f"split={split!r} is invalid: must be one of {', '.join(SPLITS)}")
    return SPLIT_START[split]


def check_training_seed(seed: int) -> None:
    """A run's seed must be an integer in ``[0, MAX_RUN_SEED)`` (the training range; module doc)."""
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < MAX_RUN_SEED:
        raise ConfigError(
            f"seed={seed!r} is invalid: a run's seed must be an integer in [0, {MAX_RUN_SEED:,}) — the training "
            f"range; {VALIDATION.start:,}+ are validation and {TEST.start:,}+ test episodes"
        )


def split_of(seed: int) -> str:
    """The range an episode seed belongs to: 'training', 'validation', 'test' or 'other'."""
    for name, span in (("training", TRAINING), ("validation", VALIDATION), ("test", TEST)):
        if seed in span:
            return name
    return "other"
