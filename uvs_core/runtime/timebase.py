"""Time as the lockstep schedule sees it: the simulator's clock, advanced by waiting (the realtime
schedule's clocks are in realtime/clock.py)."""

from __future__ import annotations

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
