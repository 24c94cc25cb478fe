"""Fixed-period ticks on the wall clock, and what each thread achieved.

Releases are absolute, on a grid shared by all threads: release_k = epoch + phase + k T. Compared
with "sleep T - elapsed" after each tick, as Algorithm 2 is written, this waits out the same
rest of the period but does not turn every late wake-up into drift, and it keeps the threads'
relative phases: the feature thread's frame grab (a SAPIEN render keeps the GIL for most of
its duration) can be placed just after the controller's tick instead of drifting onto it.

A tick that runs past its next release is a deadline miss: it is counted, the next tick starts
at once (as "wait T - elapsed" with elapsed > T would), and the grid is re-anchored there, so
the missed releases are not fired back to back (a burst of stale steps would be worse than a
late one). After a miss the thread's phase relative to the others is lost; it only mattered
while every tick fitted its period.
"""

from __future__ import annotations

import math
import threading
import time
from array import array
from collections.abc import Callable

import numpy as np

# time.sleep overshoots (docs/realtime.md): the controller polls the clock for the last stretch
# before a release instead. Polling keeps the GIL, so only the controller does it.
CONTROLLER_SPIN_S = 0.0015


def next_slot(release: float, now: float, period: float) -> float:
    """The first release on the grid through `release` (spacing `period`) not before `now`."""
    return release + max(0, math.ceil((now - release) / period)) * period


def sleep_until(deadline: float, stop: threading.Event, spin_s: float = 0.0) -> bool:
    """Sleep until time.perf_counter() reaches deadline; False as soon as `stop` is set."""
    while True:
        remaining = deadline - time.perf_counter()
        if remaining <= 0:
            return not stop.is_set()
        if remaining > spin_s:
            if stop.wait(remaining - spin_s):
                return False
        elif stop.is_set():
            return False


class ThreadStats:
    """Per thread: the start time of every tick, the compute time of ticks that did work, and
    deadline misses. Written only by its own thread; read after it has been joined."""

    def __init__(self, name: str, period_s: float):
        self.name = name
        self.period_s = period_s  # wall seconds
        self.starts = array("d")
        self.compute = array("d")
        self.idle_ticks = 0
        self.deadline_misses = 0
        self.os_priority = "normal"

    def pause(self) -> None:
        """The thread stops for a while (a re-probe): the gap is not a period."""
        self.starts.append(math.nan)

    def summary(self) -> dict:
        starts = np.asarray(self.starts)
        periods = np.diff(starts) * 1000.0
        periods, starts = periods[np.isfinite(periods)], starts[np.isfinite(starts)]
        compute = np.asarray(self.compute) * 1000.0
        period_ms = self.period_s * 1000.0
        return {
            "period_ms": period_ms,
            "ticks": int(starts.size),
            "idle_ticks": self.idle_ticks,
            "achieved_period_ms": percentiles(periods),
            "jitter_p99_ms": float(np.percentile(np.abs(periods - period_ms), 99)) if periods.size else None,
            "deadline_misses": self.deadline_misses,
            "compute_ms": percentiles(compute),
            "os_priority": self.os_priority,
        }


def percentiles(values) -> dict:
    """p50, p99 and max of `values` (None for each when there are none)."""
    values = np.asarray(values, dtype=float)
    if values.size == 0:
        return {"p50": None, "p99": None, "max": None}
    return {"p50": float(np.percentile(values, 50)), "p99": float(np.percentile(values, 99)),
            "max": float(values.max())}


class PeriodicTicker:
    """Drives one thread's loop: `for started in ticker:` runs the body once per period until stop.

    epoch : time.perf_counter() origin of the grid, the same for threads that keep phase
    phase_s : offset of this thread's releases from the epoch
    The body reports its compute time with `done(started, worked)`.
    """

    def __init__(self, stats: ThreadStats, stop: threading.Event, spin_s: float = 0.0,
                 epoch: float | None = None, phase_s: float = 0.0):
        self.stats, self.stop, self.spin_s = stats, stop, spin_s
        self.epoch = time.perf_counter() if epoch is None else epoch
        self.phase_s = phase_s

    def __iter__(self):
        return self.ticks()

    def ticks(self, while_waiting: Callable[[float], None] | None = None):
        """The ticks; with `while_waiting`, it is called with the next release until then, instead
        of sleeping (each call must return by the release it was given)."""
        period = self.stats.period_s
        release = next_slot(self.epoch + self.phase_s, time.perf_counter(), period)
        if not self._wait(release, while_waiting):
            return
        while not self.stop.is_set():
            started = time.perf_counter()
            self.stats.starts.append(started)
            yield started
            finished = time.perf_counter()
            release += period
            if finished > release:
                self.stats.deadline_misses += 1
                release = finished
            if not self._wait(release, while_waiting):
                return

    def _wait(self, release: float, while_waiting: Callable[[float], None] | None) -> bool:
        """Wait for `release`; False as soon as `stop` is set."""
        if while_waiting is None:
            return sleep_until(release, self.stop, self.spin_s)
        while not self.stop.is_set() and time.perf_counter() < release:
            while_waiting(release)
        return not self.stop.is_set()

    def done(self, started: float, worked: bool = True) -> None:
        """Record the compute time of the tick that started at `started` (or that it had nothing to do)."""
        if worked:
            self.stats.compute.append(time.perf_counter() - started)
        else:
            self.stats.idle_ticks += 1
