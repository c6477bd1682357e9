"""What a curriculum run tells its user while it runs: a labelled progress bar per stage, one line per
evaluation, a summary line per stage and a table at the end.

Lines are plain text written through ``tqdm.write`` (they do not break a live bar); a bar is drawn only
on a terminal, so a log file holds just the lines.
"""

from __future__ import annotations

import sys
from typing import TextIO

from tqdm import tqdm


def _rate(row: dict, key: str) -> str:
    return f"{float(row[key]):.2f}"


def stage_label(algorithm: str, permutation: str, k: int, n_stages: int) -> str:
    return f"{algorithm} {permutation} [stage {k + 1}/{n_stages}]"


def evaluation_line(label: str, row: dict, budget: int, best: float) -> str:
    """One evaluation: stage steps of the budget, success (and the stage's best), collisions, SPL."""
    return (
        f"{label} step {int(row['stage_timesteps']):,}/{budget:,}: success {_rate(row, 'success_rate')} "
        f"(best {best:.2f}), collisions {_rate(row, 'static_collision_rate')} static / "
        f"{_rate(row, 'dynamic_collision_rate')} dynamic, timeouts {_rate(row, 'timeout_rate')}, "
        f"SPL {_rate(row, 'spl')}"
    )


def _duration(seconds: float) -> str:
    seconds = int(round(seconds))
    if seconds < 60:
        return f"{seconds} s"
    minutes, seconds = divmod(seconds, 60)
    if minutes < 60:
        return f"{minutes} min {seconds:02d} s"
    hours, minutes = divmod(minutes, 60)
    return f"{hours} h {minutes:02d} min"


def stage_line(label: str, row: dict, best: float, seconds: float, reason: str) -> str:
    return (
        f"{label} done ({reason}) after {int(row['stage_timesteps']):,} steps in {_duration(seconds)}: "
        f"final success {_rate(row, 'success_rate')}, best {best:.2f}, SPL {_rate(row, 'spl')}"
    )


def stage_rows(rows: list[dict]) -> list[tuple[dict, float]]:
    """(last row, wall seconds) of every stage in ``rows`` (one algorithm's eval.csv rows, in order)."""
    out: list[tuple[dict, float]] = []
    start = 0.0
    for i, row in enumerate(rows):
        last_of_stage = i + 1 == len(rows) or int(rows[i + 1]["stage"]) != int(row["stage"])
        if last_of_stage:
            wall = float(row["wall_time"])
            out.append((row, max(0.0, wall - start)))
            start = wall
    return out


def results_table(results: dict[str, list[dict]]) -> str:
    """The end-of-run table: algorithm x stage, final evaluation and the stage's wall time."""
    head = ("algorithm", "stage", "success", "best", "static", "dynamic", "SPL", "steps", "wall time")
    lines = [head]
    for algorithm, rows in results.items():
        for row, seconds in stage_rows(rows):
            best = max(float(r["success_rate"]) for r in rows if int(r["stage"]) == int(row["stage"]))
            lines.append(
                (
                    algorithm,
                    f"{int(row['stage'])} {row['permutation']}",
                    _rate(row, "success_rate"),
                    f"{best:.2f}",
                    _rate(row, "static_collision_rate"),
                    _rate(row, "dynamic_collision_rate"),
                    _rate(row, "spl"),
                    f"{int(row['stage_timesteps']):,}",
                    _duration(seconds),
                )
            )
    widths = [max(len(line[i]) for line in lines) for i in range(len(head))]
    text = ["  ".join(cell.ljust(w) for cell, w in zip(line, widths)).rstrip() for line in lines]
    text.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(text)


class Reporter:
    """Prints a run's progress: ``bar`` False (``--no-progress``) keeps the lines and drops the bar."""

    def __init__(self, bar: bool = True, stream: TextIO | None = None):
        self.bar_enabled = bar
        self.stream = stream
        self._bar: tqdm | None = None

    def _out(self) -> TextIO:
        return self.stream or sys.stdout

    def line(self, text: str) -> None:
        tqdm.write(text, file=self._out())
        self._out().flush()

    def start_stage(self, label: str, budget: int, done: int) -> None:
        self.close_bar()
        self.line(f"{label} start: {budget:,} steps budget" + (f", resumed at {done:,}" if done else ""))
        if self.bar_enabled:
            # disable=None: drawn on a terminal only, so a log file keeps plain lines
            self._bar = tqdm(
                total=budget,
                initial=done,
                desc=label,
                unit="step",
                disable=None,
                file=self._out(),
                dynamic_ncols=True,
                mininterval=1.0,
            )

    def advance(self, stage_steps: int) -> None:
        if self._bar is not None and not self._bar.disable:
            self._bar.update(max(0, stage_steps - self._bar.n))

    def evaluation(self, label: str, row: dict, budget: int, best: float) -> None:
        if self._bar is not None and not self._bar.disable:
            self._bar.set_postfix_str(f"success {float(row['success_rate']):.2f}", refresh=False)
        self.line(evaluation_line(label, row, budget, best))

    def close_bar(self) -> None:
        if self._bar is not None:
            self._bar.close()
            self._bar = None
