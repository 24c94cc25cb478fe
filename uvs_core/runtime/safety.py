"""The last step before any velocity command reaches an arm, for every arm and both schedules.

The controller and the probes ask for a command; CommandGuard.limit returns one that keeps, per
joint and per control period dt:
  - |u_i| <= the arm's velocity limit;
  - |u_i - u_prev_i| <= a_max dt (safety.max_acceleration_rad_s2);
  - the joint inside its range shrunk by safety.position_margin_rad, with room left to brake at
    a_max: a joint moving toward a limit goes no faster than it can still stop before it, and a
    joint at its limit is never driven further.
`position_limited` names the joints of the last command held back by their position bound.
A command that is not finite or has the wrong shape is taken as a request to stop (ramped at
a_max like any other). A stop for safety (features lost or stale, the run ending, an error,
a signal) is not ramped: it is sent at once through the driver's stop(), because moving on
along a command computed from features that can no longer be trusted is the greater risk; the
arm's own drive decelerates. `stopped()` tells the guard the arm was commanded to zero.

Scaling keeps the joint-space direction of the command (and so its straight image path) where it
can: the whole command is slowed as a joint nears its limit; only the components that would push
a joint past its limit are dropped.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..records import clamp_preserving_direction

TOLERANCE = 1e-12  # of the final clip: floating-point dust, not a real excess
# The realtime arm thread commands zero when the controller has sent nothing new for this many
# control periods (a tick starved of CPU); the guard leaves joints the room to coast that long.
COMMAND_HOLD_PERIODS = 3


@dataclass
class GuardCounts:
    """How often the guard changed a command, by reason (a command can count for several)."""

    not_finite: int = 0
    velocity: int = 0
    acceleration: int = 0
    position: int = 0
    hard_brake: int = 0  # a joint braked by more than a_max dt: the arm had gone further than commanded

    def as_dict(self) -> dict:
        return dict(self.__dict__)


@dataclass
class CommandGuard:
    velocity_limits: np.ndarray  # (n,) rad/s
    position_limits: np.ndarray  # (n, 2) rad, +-inf where a joint has none
    dt: float  # s, the control period: the acceleration limit is per dt
    position_margin: float = 0.0  # rad
    max_acceleration: float | None = None  # rad/s^2, None: no limit
    hold_s: float | None = None  # s, the longest a command can stay in force (None: dt); the room it needs
    previous: np.ndarray = field(init=False)
    counts: GuardCounts = field(init=False, default_factory=GuardCounts)
    # the joints the last command asked to move toward a limit faster than they can still stop
    # before it (the judge's blocked-by-limit test reads them; they change no number here)
    position_limited: tuple[int, ...] = field(init=False, default=())

    def __post_init__(self):
        self.velocity_limits = np.asarray(self.velocity_limits, float)
        limits = self.hard_limits = np.asarray(self.position_limits, float)
        lower, upper = limits[:, 0] + self.position_margin, limits[:, 1] - self.position_margin
        finite = np.asarray(np.isfinite(limits).all(axis=1))
        middle = np.where(finite, np.where(finite[:, None], limits, 0.0).mean(axis=1), 0.0)
        narrow = lower > upper  # a range narrower than two margins: keep the joint at its middle
        self.lower, self.upper = np.where(narrow, middle, lower), np.where(narrow, middle, upper)
        self.previous = np.zeros_like(self.velocity_limits)
        self.hold_s = self.dt if self.hold_s is None else self.hold_s

    def limits(self) -> dict:
        """The limits it enforces, for the summary (benchmarks check the record against them)."""
        return {"velocity_rad_s": self.velocity_limits, "position_rad": self.hard_limits,
                "position_margin_rad": self.position_margin, "max_acceleration_rad_s2": self.max_acceleration,
                "control_period_s": self.dt}

    def stopped(self) -> None:
        self.previous = np.zeros_like(self.velocity_limits)

    def limit(self, u, q: np.ndarray) -> np.ndarray:
        """The command to send for the requested `u` (n,) at joint positions `q` (n,), rad."""
        u = np.asarray(u, dtype=float)
        if u.shape != self.previous.shape or not np.all(np.isfinite(u)):
            self.counts.not_finite += 1
            u = np.zeros_like(self.previous)
        within_speed = clamp_preserving_direction(u, self.velocity_limits)
        self.counts.velocity += int(not np.array_equal(within_speed, u))
        low, high = self._position_bounds(np.asarray(q, float))
        self.position_limited = tuple(int(i) for i in np.flatnonzero((within_speed > high + TOLERANCE)
                                                                     | (within_speed < low - TOLERANCE)))
        within_range = self._slow_toward_limits(within_speed, low, high)
        command, step_low, step_high = within_range, -self.velocity_limits, self.velocity_limits
        if self.max_acceleration is not None:
            step = self.max_acceleration * self.dt
            command = self.previous + clamp_preserving_direction(within_range - self.previous, np.full_like(u, step))
            self.counts.acceleration += int(not np.allclose(command, within_range, rtol=0, atol=TOLERANCE))
            step_low = np.maximum(step_low, self.previous - step)
            step_high = np.minimum(step_high, self.previous + step)
        # What the direction-preserving steps above cannot guarantee together (a joint braking
        # for its limit while the command turns) is enforced joint by joint; where the bounds
        # contradict (the arm did not follow earlier commands), the position bound wins.
        clipped = np.clip(np.clip(command, step_low, step_high), low, high)
        if self.max_acceleration is not None:
            self.counts.hard_brake += int(np.any(np.abs(clipped - self.previous)
                                                 > self.max_acceleration * self.dt + TOLERANCE))
        self.counts.position += int(not np.array_equal(within_range, within_speed)
                                    or not np.allclose(clipped, command, rtol=0, atol=TOLERANCE))
        self.previous = clipped
        return clipped.copy()

    def _position_bounds(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Per joint, the velocity range that still lets it stop inside [lower, upper]."""
        return -self._stoppable_speed(q - self.lower), self._stoppable_speed(self.upper - q)

    def _stoppable_speed(self, room: np.ndarray) -> np.ndarray:
        """The largest speed v with which a joint `room` rad from its limit can still stop before
        it: held for hold_s, then braking by a_max dt per period (v hold + v^2 / (2 a_max) <= room)."""
        room = np.maximum(room, 0.0)
        with np.errstate(invalid="ignore"):  # inf room (no limit) gives inf speed
            hold = self.hold_s
            assert hold is not None, "__post_init__ sets it"
            if self.max_acceleration is None:
                return room / hold
            a = self.max_acceleration
            return np.where(np.isfinite(room), a * (np.sqrt(hold * hold + 2.0 * room / a) - hold), np.inf)

    @staticmethod
    def _slow_toward_limits(u: np.ndarray, low: np.ndarray, high: np.ndarray) -> np.ndarray:
        """Drop the components pushing a joint at its limit further; slow the whole rest so that
        no joint moves toward its limit faster than it can stop."""
        blocked = ((u > 0) & (high <= 0)) | ((u < 0) & (low >= 0))
        u = np.where(blocked, 0.0, u)
        allowed = np.where(u > 0, high, -low)
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            fractions = np.where(u != 0, allowed / np.abs(u), np.inf)
        scale = min(1.0, float(np.min(fractions, initial=np.inf)))
        return u * scale
