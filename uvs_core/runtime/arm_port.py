"""The one way the realtime threads reach the arm driver.

Drivers need not be thread-safe (serial_arm is not), so every call goes through one lock. The
port also holds the stop latch: once `halt()` has commanded zero velocity, later commands are
dropped, so a thread that was still computing when the run ended cannot start the arm again.
"""

from __future__ import annotations

import threading

import numpy as np

from ..records import JointState
from ..stages import ArmDriver
from .joint_history import JointHistory
from .session import stop_safely


class ArmPort:
    def __init__(self, arm: ArmDriver, history: JointHistory):
        self.arm = arm
        self.history = history
        self._lock = threading.Lock()
        self._halted = False
        self.dropped_after_halt = 0
        self.driver_clamped = 0  # commands the driver changed (the controller should respect the limits itself)
        self.halt_failures: list[str] = []

    def read_state(self) -> JointState:
        with self._lock:
            state = self.arm.read_state()
        self.history.add(state)
        return state

    def send_velocity(self, u: np.ndarray) -> np.ndarray | None:
        """Send u; return what the driver sent, or None when dropped because the port is halted."""
        with self._lock:
            if self._halted:
                self.dropped_after_halt += 1
                return None
            sent = self.arm.send_velocity(u)
        if not np.array_equal(sent, u):
            self.driver_clamped += 1
        return sent

    def halt(self) -> None:
        """Command zero velocity and refuse any further command. Never raises: it runs on error
        paths; a failure is logged and kept in halt_failures."""
        with self._lock:
            self._halted = True
            stop_safely(self.arm, self.halt_failures)
