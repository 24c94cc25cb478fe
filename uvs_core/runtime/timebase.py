"""Time as the schedules see it: simulated (advancing the simulator) or the wall clock."""

from __future__ import annotations

import time

from ..capabilities import Steppable


class SimulatedTime:
    """Lockstep time: `wait` advances the simulated world, so runs are deterministic."""

    def __init__(self, world: Steppable):
        self.world = world

    def now(self) -> float:
        return self.world.sim_time

    def wait(self, duration_s: float) -> None:
        if duration_s > 0:
            self.world.advance(duration_s)


class WallTime:
    """Realtime: the world (hardware or a simulator thread) moves on its own."""

    def __init__(self, rate_factor: float = 1.0):
        self.rate_factor = rate_factor  # simulated seconds per wall second
        self._start = time.monotonic()

    def now(self) -> float:
        return (time.monotonic() - self._start) * self.rate_factor

    def wait(self, duration_s: float) -> None:
        if duration_s > 0:
            time.sleep(duration_s / self.rate_factor)
