"""Torch's CPU thread count, chosen from the load that other processes put on the machine.

With two threads a team waits at every barrier for whichever thread the scheduler preempted, so one
thread is faster as soon as another process keeps a core busy, whatever OpenMP's wait policy
(figures: ``docs/benchmarks.md``, "Threads on a shared machine").

``--torch-threads auto`` (an opt-in; the trainer's default is a fixed count) starts with the cores'
count (at most 2) unless others already load the machine, and ``poll()``, called from the training loop, re-checks every
``interval`` seconds. The others' load is the machine's busy CPU time (``/proc/stat``) minus this
process's own (``os.times``) over the same window, in cores; at or above ``busy`` it drops to one
thread, at or below ``free`` it goes back up (the gap keeps it from flapping). Where ``/proc/stat`` is
missing, the 1-minute load average minus the process's own use stands in (it lags by about a minute).
"""

from __future__ import annotations

import os
import time
from typing import Callable


def _own_cpu_seconds() -> float:
    times = os.times()
    return times.user + times.system


def _machine_busy_seconds() -> float | None:
    """CPU-seconds all cores have spent busy since boot (``/proc/stat``), or None where unavailable."""
    try:
        with open("/proc/stat") as f:
            fields = [int(v) for v in f.readline().split()[1:]]
    except (OSError, ValueError):
        return None
    idle = fields[3] + (fields[4] if len(fields) > 4 else 0)  # idle + iowait
    busy = sum(fields[:8]) - idle  # user nice system idle iowait irq softirq steal
    return busy / os.sysconf("SC_CLK_TCK")


class ThreadGovernor:
    """Sets torch's intra-op threads to ``max_threads`` or 1 from the others' load (see the module doc)."""

    def __init__(
        self,
        max_threads: int,
        interval: float = 30.0,
        busy: float = 0.6,
        free: float = 0.3,
        clock: Callable[[], float] = time.monotonic,
        machine: Callable[[], float | None] = _machine_busy_seconds,
        load: Callable[[], float] = lambda: os.getloadavg()[0],
        cpu: Callable[[], float] = _own_cpu_seconds,
        apply: Callable[[int], None] | None = None,
        sleep: Callable[[float], None] = time.sleep,
        startup_window: float = 0.5,
    ):
        self.max_threads = max(1, int(max_threads))
        self.interval, self.busy, self.free = interval, busy, free
        self._clock, self._machine, self._load, self._cpu = clock, machine, load, cpu
        self._apply = apply or _set_torch_threads
        self._mark()
        if self._machine_seconds is not None:  # a first look at the others before training starts
            sleep(startup_window)
        self.others = self._others()
        """The others' load (cores) at the last check."""
        self.threads = 1 if self.others >= busy else self.max_threads
        self._apply(self.threads)

    def _mark(self) -> None:
        self._wall, self._cpu_seconds, self._machine_seconds = self._clock(), self._cpu(), self._machine()

    def _others(self) -> float:
        """The others' load since the last mark, in cores; marks now."""
        wall, own, machine = self._wall, self._cpu_seconds, self._machine_seconds
        self._mark()
        span = max(self._wall - wall, 1e-9)
        own_share = (self._cpu_seconds - own) / span
        if machine is not None and self._machine_seconds is not None:
            return max(0.0, (self._machine_seconds - machine) / span - own_share)
        return max(0.0, float(self._load()) - own_share)

    def poll(self) -> int | None:
        """Re-check once ``interval`` seconds have passed; returns the new thread count when it changed."""
        if self._clock() - self._wall < self.interval:
            return None
        self.others = self._others()
        wanted = self.threads
        if self.others >= self.busy:
            wanted = 1
        elif self.others <= self.free:
            wanted = self.max_threads
        if wanted == self.threads:
            return None
        self.threads = wanted
        self._apply(wanted)
        return wanted


def _set_torch_threads(n: int) -> None:
    import torch

    torch.set_num_threads(n)


_GOVERNOR: ThreadGovernor | None = None


def install(governor: ThreadGovernor | None) -> None:
    """Make ``governor`` the one ``poll()`` consults (None: fixed threads, nothing to poll)."""
    global _GOVERNOR
    _GOVERNOR = governor


def poll() -> int | None:
    """``ThreadGovernor.poll`` of the installed governor (a no-op without one); cheap between checks."""
    return _GOVERNOR.poll() if _GOVERNOR is not None else None


def parse_threads(value: str) -> int | None:
    """``--torch-threads`` value: 'auto' (None) or a count >= 1; ValueError names what is allowed."""
    if value == "auto":
        return None
    try:
        n = int(value)
    except ValueError:
        n = 0
    if n < 1:
        raise ValueError(f"--torch-threads={value} is invalid: must be 'auto' or an integer >= 1")
    return n


def use_threads(value: int | str) -> str:
    """Torch's thread count for the whole run: fixed, or the load-following governor for 'auto'; returns
    the line that says which."""
    import torch

    count = parse_threads(str(value))
    if count is None:  # a team of 2 threads waits on a preempted one next to any busy process: 1 then
        governor = ThreadGovernor(min(2, os.cpu_count() or 1))
        install(governor)
        return f"torch threads: auto, {governor.threads} (other processes' load {governor.others:.2f})"
    torch.set_num_threads(count)
    return f"torch threads: {count}"
