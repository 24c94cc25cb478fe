"""The data clock of a realtime run: the clock in which frames and joint states are timestamped.

With a simulator that is its sim time (the simulator's own thread advances it with the wall
clock, and it stamps frames and joint states with it); with hardware, time.monotonic(), which
the drivers use. Thread periods are kept on the wall clock instead (see periodic.py): the data
clock of a simulator moves in whole physics steps and stalls while a frame renders.
"""

from __future__ import annotations

import time

from ...errors import DeviceError


class MonotonicClock:
    """Hardware: time.monotonic(), the clock the drivers stamp their data with."""

    rate_factor = 1.0

    def now(self) -> float:
        return time.monotonic()

    def wait(self, duration_s: float) -> None:
        if duration_s > 0:
            time.sleep(duration_s)


class SimulatorClock:
    """A simulator running in realtime: now() is its sim time; wait() lasts `duration_s` of sim
    time, so moves timed with it (the estimator's probes) have the intended extent even when the
    simulator falls behind the wall clock."""

    POLL_S = 0.001
    STALL_S = 5.0  # wall seconds past the expected end before concluding the simulator stopped

    def __init__(self, simulator, rate_factor: float):
        self.simulator = simulator  # has a `sim_time` property
        self.rate_factor = rate_factor

    def now(self) -> float:
        return self.simulator.sim_time

    def wait(self, duration_s: float) -> None:
        if duration_s <= 0:
            return
        target = self.now() + duration_s
        give_up = time.perf_counter() + duration_s / self.rate_factor + self.STALL_S
        time.sleep(duration_s / self.rate_factor)
        while self.now() < target:
            if time.perf_counter() > give_up:
                raise DeviceError(f"realtime simulation: sim time stopped advancing at {self.now():.3f} s "
                                  f"(waited for {target:.3f} s)")
            time.sleep(self.POLL_S)
