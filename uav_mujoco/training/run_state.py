"""Progress of one algorithm's curriculum run, kept consistent across kills.

A *point* is what a resume restarts from: the checkpoint written at an evaluation, the number of
``eval.csv`` rows up to it, the best score per stage, the cumulative wall time and the next evaluation
step. At every evaluation the trainer writes, in this order: the checkpoint (atomically, a new file), the
evaluation rows, then ``state.json`` naming the new point — the commit. A kill anywhere before the commit
leaves the previous point in force: its rows are kept, later rows and the orphan checkpoint are
dropped on resume, and the evaluation is redone. The last two points are kept, so an unreadable latest
checkpoint falls back to the one before (with a warning naming the file).
"""

from __future__ import annotations

import csv
import io
import json
import time
import warnings
from dataclasses import asdict, dataclass, field
from pathlib import Path

from uav_mujoco.agents.loading import vecnormalize_path
from uav_mujoco.atomic import write_bytes_atomic
from uav_mujoco.errors import ConfigError

EVAL_COLUMNS = [
    "algorithm",
    "stage",
    "permutation",
    "timesteps",
    "stage_timesteps",
    "wall_time",
    "episodes",
    "success_rate",
    "collision_rate",
    "static_collision_rate",
    "dynamic_collision_rate",
    "timeout_rate",
    "mean_path_length",
    "mean_success_path_length",
    "mean_optimal_length",
    "spl",
    "mean_return",
    "mean_steps",
    "uav_collision_rate",
]
"""eval.csv's columns; ``uav_collision_rate`` is filled by multi-UAV stages only (``RunConfig.uavs`` > 1),
whose figures are per UAV."""
STATE_VERSION = 2
KEEP_POINTS = 2


class RunFolderError(ConfigError):
    """A run folder that cannot be resumed as it is; the message says what is wrong and what to do."""


@dataclass
class Point:
    """A consistent place to resume the current stage from."""

    checkpoint: str
    """File name under ``checkpoints/``."""
    timesteps: int
    rows: int
    best: dict[str, float]
    wall_time: float
    next_eval: int
    """Stage steps at which the next evaluation falls due."""


@dataclass
class RunState:
    done: list[int] = field(default_factory=list)
    current: int | None = None
    stage_start: int = 0
    stage_rows: int = 0
    """Rows written before the current stage began (a stage restarted from scratch keeps these)."""
    rows: int = 0
    best: dict[str, float] = field(default_factory=dict)
    wall_time: float = 0.0
    next_eval: int = 0
    points: list[Point] = field(default_factory=list)
    version: int = STATE_VERSION

    def to_json(self) -> str:
        return json.dumps(asdict(self), indent=2, sort_keys=True)

    @classmethod
    def from_json(cls, text: str, path: Path) -> "RunState":
        try:
            raw = json.loads(text)
            raw.setdefault("version", 1)  # state files before this format had no version
            points = [Point(**p) for p in raw.pop("points", [])]
            state = cls(**raw, points=points)
        except (json.JSONDecodeError, TypeError) as error:
            raise RunFolderError(
                f"{path} is unreadable ({error}): the run cannot be resumed safely; restore the file or start a new run"
            ) from None
        if state.version != STATE_VERSION:
            raise RunFolderError(
                f"{path} has state version {state.version}, this trainer writes {STATE_VERSION}: start a new run"
            )
        return state


def load_rows(path: Path) -> list[dict]:
    if not path.exists():
        return []
    with path.open() as f:
        return list(csv.DictReader(f))


def write_rows(path: Path, rows: list[dict]) -> None:
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=EVAL_COLUMNS)
    writer.writeheader()
    writer.writerows(rows)
    write_bytes_atomic(path, buf.getvalue().encode())


class Progress:
    """The state, rows and checkpoints of ``folder`` (one algorithm), loaded for a resume."""

    def __init__(self, folder: Path):
        self.folder = Path(folder)
        self.state_path = self.folder / "state.json"
        self.eval_path = self.folder / "eval.csv"
        self.checkpoints = self.folder / "checkpoints"
        rows = load_rows(self.eval_path)
        if self.state_path.exists():
            self.state = RunState.from_json(self.state_path.read_text(), self.state_path)
        elif rows or (self.checkpoints.exists() and any(self.checkpoints.iterdir())):
            raise RunFolderError(
                f"{self.folder} holds evaluations or checkpoints but no state.json, so where the run stopped is "
                f"unknown: restore state.json, or move {self.eval_path.name} and checkpoints/ away to restart "
                f"this algorithm from scratch"
            )
        else:
            self.state = RunState()
        if len(rows) < self.state.rows:
            raise RunFolderError(
                f"{self.eval_path} holds {len(rows)} rows but state.json records {self.state.rows}: "
                f"the file was edited or lost; restore it or start a new run"
            )
        self.rows = rows[: self.state.rows]  # rows after the last commit are redone
        self._segment_start = time.time()
        self._wall_base = self.state.wall_time

    # -- time ----------------------------------------------------------------------------------------
    def wall_time(self) -> float:
        """Seconds of training over every process of this run."""
        return self._wall_base + time.time() - self._segment_start

    # -- stage life ----------------------------------------------------------------------------------
    def begin_stage(self, k: int, stage_start: int, first_eval: int) -> None:
        s = self.state
        s.current, s.stage_start, s.next_eval, s.points = k, stage_start, first_eval, []
        s.stage_rows = s.rows = len(self.rows)  # a stage restarted after unreadable checkpoints drops its rows
        self._commit()

    def resume_point(self, load):
        """The model of the newest readable point of the current stage (``load(path)`` reads one), or None
        when none is readable; rows, best, time and next evaluation go back to that point."""
        for point in reversed(list(self.state.points)):
            path = self.checkpoints / point.checkpoint
            try:
                model = load(path)
            except Exception as error:  # a truncated or corrupt zip: fall back to the previous point
                warnings.warn(
                    f"checkpoint {path} is unreadable ({type(error).__name__}: {error}); "
                    f"falling back to the previous one",
                    RuntimeWarning,
                    stacklevel=2,
                )
                continue
            self._restore(point)
            return model
        if self.state.points:
            warnings.warn(
                f"no readable checkpoint for stage {self.state.current + 1}: it restarts from its beginning",
                RuntimeWarning,
                stacklevel=2,
            )
        self.rows = self.rows[: self.state.stage_rows]
        return None

    def _restore(self, point: Point) -> None:
        s = self.state
        self.rows = self.rows[: point.rows]
        s.rows, s.best, s.next_eval = point.rows, dict(point.best), point.next_eval
        s.wall_time = self._wall_base = point.wall_time
        self._segment_start = time.time()
        s.points = [p for p in s.points if p.timesteps <= point.timesteps]

    def record(self, row: dict, checkpoint_writer, timesteps: int, next_eval: int) -> None:
        """Commit an evaluation: checkpoint first, then the rows, then state.json."""
        name = f"stage{row['stage']}_{timesteps}.zip"
        checkpoint_writer(self.checkpoints / name)
        self.rows.append(row)
        write_rows(self.eval_path, self.rows)
        s = self.state
        s.rows, s.next_eval, s.wall_time = len(self.rows), next_eval, self.wall_time()
        s.points = (s.points + [Point(name, timesteps, len(self.rows), dict(s.best), s.wall_time, next_eval)])[
            -KEEP_POINTS:
        ]
        self._commit()
        self._remove_orphans()

    def finish_stage(self, k: int) -> None:
        s = self.state
        s.done = sorted(set(s.done) | {k})
        s.current, s.points, s.rows, s.wall_time = None, [], len(self.rows), self.wall_time()
        self._commit()
        self._remove_orphans()

    def append_row(self, row: dict) -> None:
        """A row outside the checkpointed cadence (a stage's closing evaluation), committed at once."""
        self.rows.append(row)
        write_rows(self.eval_path, self.rows)
        self.state.rows = len(self.rows)
        self._commit()

    def _commit(self) -> None:
        write_bytes_atomic(self.state_path, self.state.to_json().encode())

    def _remove_orphans(self) -> None:
        """Delete checkpoint files no kept point refers to (older points and uncommitted writes)."""
        if not self.checkpoints.exists():
            return
        keep = {p.checkpoint for p in self.state.points}
        keep |= {vecnormalize_path(p).name for p in keep}
        for path in self.checkpoints.iterdir():
            if path.name not in keep and not path.name.startswith("."):
                path.unlink(missing_ok=True)

    def clean_after_resume(self) -> None:
        """Write back the rows kept by the resume (uncommitted ones dropped) and delete orphan checkpoints."""
        if self.eval_path.exists() or self.rows:
            write_rows(self.eval_path, self.rows)
        self._remove_orphans()
