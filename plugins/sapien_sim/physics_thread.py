"""PhysicsThread: a daemon thread that steps a world's physics with the wall clock.

Sim time tracks wall time x rate_factor: the thread runs the physics steps that are due, one
lock acquisition per step (so camera renders interleave), and sleeps until the next one is due.
When the machine cannot keep up, sim time falls behind.
"""

from __future__ import annotations

import threading
import time


class PhysicsThread:
    """Steps `world` (a SimWorld) from start() to stop(); a failure is kept in `error` for the arm's
    next call to raise."""

    def __init__(self, world):
        self._world = world
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self.rate_factor = 1.0
        self.error: BaseException | None = None

    @property
    def running(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    def start(self, rate_factor: float = 1.0) -> None:
        if not rate_factor > 0:
            raise ValueError(f"start_realtime: rate_factor must be > 0, got {rate_factor}")
        if self.running:
            raise RuntimeError("start_realtime: the simulation already runs in realtime")
        self.rate_factor, self.error = float(rate_factor), None
        self._stop.clear()
        self._thread = threading.Thread(target=self._run, name="sapien-realtime", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        world, dt = self._world, self._world.dt
        wall0, sim0 = time.perf_counter(), world.sim_time
        try:
            while not self._stop.is_set():
                due = sim0 + (time.perf_counter() - wall0) * self.rate_factor
                behind = int((due - world.sim_time) / dt)
                if behind > 0:
                    world.step(1)
                else:  # sleep until the next step is due
                    self._stop.wait(max(0.0, (world.sim_time + dt - due) / self.rate_factor))
        except BaseException as exc:  # surfaced by the arm's next call
            self.error = exc

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
        self._thread = None
