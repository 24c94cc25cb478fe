"""The one command path: every velocity command, stop and halt reaches the arm driver here.

ArmCommands owns the three things that must agree on what the arm was last told:
  - the CommandGuard (safety.py), which limits each command against the one before it (under a
    lock of its own, so the controller thread limiting a command never waits for a driver call);
  - the driver calls, under one lock (drivers need not be thread-safe: serial_arm is not);
  - the stop latch: once `halt()` has commanded zero, later commands are dropped, so a thread
    still computing when the run ended cannot start the arm again.

A command is limited, then forwarded (`send` does both at once, for one thread). The realtime
schedule limits in the controller thread and forwards in the arm thread; every zero sent
outside the guard's ramp (a stop for safety, the arm thread's watchdog, a stop) starts a new
epoch, and a command limited in an older epoch is limited again, from rest, before it is sent.
A command ramped from one the arm never received (the relay forwards only the newest, and a
newer one superseded it) is limited again from what the arm was last sent: the guard always
ramps from what the arm was really told last.

Every command the driver received is kept, with its time and cause, until the recorder takes it
(`take_received`) for commands.jsonl: the acceleration the arm was really asked for can be
recomputed from the record, watchdog zeros and stops included.
"""

from __future__ import annotations

import collections
import logging
import threading
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..records import JointState
from ..stages import ArmDriver
from .safety import CommandGuard

log = logging.getLogger("uvs")


@dataclass(frozen=True)
class GuardedCommand:
    """A command within the safety limits, ready to forward.

    u : (n,) rad/s, what the guard allowed
    requested : (n,) rad/s, what was asked for (zero for a stop), to limit again after a stop
    q : (n,) rad, the joint positions it was limited at
    epoch : the epoch of ArmCommands it was limited in
    ramped_from : (n,) rad/s, the command the guard ramped from (None for a zero for safety)
    reason : why it is a zero for safety (None for a command of the law)
    cause : what asked for it, for commands.jsonl ("control", "probe", "brake", "unwind", "safety_zero", "watchdog")
    position_limited : the joints the guard held back by their position bound (indices)
    """

    u: np.ndarray
    requested: np.ndarray
    q: np.ndarray
    epoch: int
    reason: str | None = None
    cause: str = "control"
    position_limited: tuple[int, ...] = ()
    ramped_from: np.ndarray | None = None


@dataclass
class CommandCounts:
    """What the command path did besides forwarding commands, for the summary."""

    safety_zeros: int = 0  # zeros for safety (features lost or stale, a bad command, a watchdog)
    relimited_after_stop: int = 0  # commands limited before a stop, limited again from rest
    relimited_after_superseded: int = 0  # ramped from a command never sent (superseded), limited again
    dropped_after_halt: int = 0
    driver_clamped: int = 0  # commands the driver changed (the guard should have kept them within its limits)

    def as_dict(self) -> dict:
        return dict(self.__dict__)


class ArmCommands:
    def __init__(self, arm: ArmDriver, guard: CommandGuard, halt_failures: list[str] | None = None):
        self.arm, self.guard = arm, guard
        self.counts = CommandCounts()
        self.halt_failures = halt_failures if halt_failures is not None else []
        self._guard_lock = threading.Lock()  # the guard and the epoch
        self._driver_lock = threading.Lock()  # the driver, the latch and the commands received
        self._epoch = 0
        self._forwarded = np.zeros_like(guard.previous)  # the last command forwarded, as the guard allowed it
        self._halted = False
        self._now: Callable[[], float] | None = None  # the run's clock, for the times of the commands received
        self._received: collections.deque[dict] = collections.deque()

    def stamp_with(self, now: Callable[[], float]) -> None:
        """Stamp every command received from now on with `now()` (the run's data clock)."""
        self._now = now

    # ----- limiting ---------------------------------------------------------------------------------
    def limit(self, u, q: np.ndarray, cause: str = "control") -> GuardedCommand:
        """`u` (n,) rad/s limited by the guard at joint positions `q` (n,) rad."""
        with self._guard_lock:
            ramped_from = self.guard.previous.copy()
            u_limited = self.guard.limit(u, q)
            return GuardedCommand(u_limited, np.asarray(u, float), q, self._epoch, cause=cause,
                                  position_limited=self.guard.position_limited, ramped_from=ramped_from)

    def safety_zero(self, reason: str, cause: str = "safety_zero") -> GuardedCommand:
        """A zero for safety: not ramped (moving on along a command computed from features that
        can no longer be trusted is the greater risk; the arm's own drive decelerates)."""
        with self._guard_lock:
            self._rest()
            self.counts.safety_zeros += 1
            zero = np.zeros_like(self.guard.previous)
            return GuardedCommand(zero, zero, zero, self._epoch, reason, cause)

    # ----- reaching the driver ----------------------------------------------------------------------
    def forward(self, command: GuardedCommand) -> np.ndarray | None:
        """Send `command`; return what the driver sent, or None when dropped after a halt."""
        with self._driver_lock:
            if self._halted:
                self.counts.dropped_after_halt += 1
                return None
            with self._guard_lock:
                u, relimited = command.u, command.epoch != self._epoch
                superseded = (not relimited and command.ramped_from is not None
                              and not np.array_equal(command.ramped_from, self._forwarded))
                if relimited:  # the arm was stopped after this was limited
                    u = self.guard.limit(command.requested, command.q)
                    self.counts.relimited_after_stop += 1
                elif superseded:  # ramped from a command the arm never got: ramp from the one it did
                    self.guard.previous = self._forwarded.copy()
                    u = self.guard.limit(command.requested, command.q)
                    self.counts.relimited_after_superseded += 1
                self._forwarded = u
                if command.reason is not None:  # a zero for safety: the guard starts from rest, as the arm does
                    self._rest()
            sent = self.arm.send_velocity(u)
            self._keep(sent, command.cause, command.reason, relimited, superseded)
        if not np.array_equal(sent, u):
            self.counts.driver_clamped += 1
        return sent

    def send(self, u, q: np.ndarray, cause: str = "control") -> np.ndarray | None:
        """Limit and forward in one call (one thread: lockstep, the probes)."""
        return self.forward(self.limit(u, q, cause))

    def send_at_present(self, u, cause: str) -> np.ndarray | None:
        """`send` at the joint positions read now."""
        return self.send(u, self.read_state().q, cause)

    def read_state(self) -> JointState:
        with self._driver_lock:
            return self.arm.read_state()

    # ----- stopping ---------------------------------------------------------------------------------
    def stop(self) -> None:
        """Command zero velocity at once (raises if the driver fails: for use while running)."""
        with self._driver_lock:
            self.arm.stop()
            with self._guard_lock:
                self._rest()
            self._keep(np.zeros_like(self.guard.previous), "stop")

    def halt(self) -> None:
        """Command zero velocity and refuse any further command. Never raises: it runs on exit
        paths; a failure is logged and kept in halt_failures."""
        with self._driver_lock:
            self._halted = True
            with self._guard_lock:
                self._rest()
            if self.arm.is_connected:
                stop_safely(self.arm, self.halt_failures)
                self._keep(np.zeros_like(self.guard.previous), "halt")

    @property
    def halted(self) -> bool:
        return self._halted

    @property
    def at_rest(self) -> bool:
        """Whether the arm was last told zero velocity."""
        return not np.any(self.guard.previous)

    def _rest(self) -> None:
        self.guard.stopped()
        self._forwarded = np.zeros_like(self.guard.previous)
        self._epoch += 1

    def _keep(self, u: np.ndarray, cause: str, reason: str | None = None, relimited: bool = False,
              superseded: bool = False) -> None:
        entry = {"t": self._time(), "u": u, "cause": cause}
        if reason is not None:
            entry["reason"] = reason
        if relimited:
            entry["relimited_after_stop"] = True
        if superseded:
            entry["relimited_after_superseded"] = True
        self._received.append(entry)

    def _time(self) -> float | None:
        """The run's clock, or None when it cannot tell (a simulator that failed: halt() runs on
        error paths and must not raise)."""
        if self._now is None:
            return None
        try:
            return self._now()
        except Exception:
            return None

    def take_received(self) -> list[dict]:
        """The commands the driver received since the last call, oldest first (commands.jsonl)."""
        taken = []
        while self._received:
            taken.append(self._received.popleft())
        return taken


def stop_safely(arm: ArmDriver, failures: list[str]) -> None:
    """Command zero velocity; never raises (it runs on error paths): a failure is logged and
    appended to `failures`."""
    if not arm.is_connected:
        return
    try:
        arm.stop()
    except Exception as exc:
        failures.append(str(exc))
        log.error("could not command the arm to stop: %s", exc)
