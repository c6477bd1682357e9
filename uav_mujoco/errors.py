"""Errors raised where bad input enters the package."""

from __future__ import annotations

import math
from typing import Any, Iterable


class ConfigError(ValueError):
    """An invalid configuration value; the message names the field, the value and what is allowed."""


class LayoutError(RuntimeError):
    """A scene layout could not be generated with the requested parameters."""


def fail(owner: str, field: str, value: Any, allowed: str) -> None:
    raise ConfigError(f"{owner}.{field}={value!r} is invalid: {allowed}")


def check_positive(owner: str, field: str, value: float) -> None:
    if not _finite(value) or value <= 0:
        fail(owner, field, value, "must be a finite number > 0")


def check_non_negative(owner: str, field: str, value: float) -> None:
    if not _finite(value) or value < 0:
        fail(owner, field, value, "must be a finite number >= 0")


def check_int_range(owner: str, field: str, value: Any, lo: int, hi: int | None = None) -> None:
    if isinstance(value, bool) or not isinstance(value, int) or value < lo or (hi is not None and value > hi):
        upper = "" if hi is None else f" and <= {hi}"
        fail(owner, field, value, f"must be an integer >= {lo}{upper}")


def check_choice(owner: str, field: str, value: Any, choices: Iterable[str]) -> None:
    choices = tuple(choices)
    if value not in choices:
        fail(owner, field, value, f"must be one of {', '.join(repr(c) for c in choices)}")


def check_range_pair(owner: str, field: str, value: Any, lo: float = 0.0, hi: float = math.inf) -> None:
    """A (low, high) pair with lo < low <= high <= hi."""
    try:
        a, b = (float(v) for v in value)
    except (TypeError, ValueError):
        fail(owner, field, value, "must be a pair (low, high) of numbers")
    if not (_finite(a) and _finite(b)) or a <= lo or b < a or b > hi:
        limit = "" if hi == math.inf else f", high <= {hi:g}"
        fail(owner, field, value, f"must be a pair (low, high) with {lo:g} < low <= high{limit}")


def check_vector(owner: str, field: str, value: Any, n: int = 3) -> None:
    try:
        values = [float(v) for v in value]
    except (TypeError, ValueError):
        fail(owner, field, value, f"must be {n} positive numbers")
    if len(values) != n or not all(_finite(v) and v > 0 for v in values):
        fail(owner, field, value, f"must be {n} finite numbers > 0")


def _finite(value: Any) -> bool:
    try:
        return math.isfinite(float(value))
    except (TypeError, ValueError):
        return False
