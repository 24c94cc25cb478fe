"""Is the run blocked by a joint at its limit? The judge's test, and what can be done about it.

Blocked: over the last `window_s` the guard held the same joint back by its position bound on
at least HELD_FRACTION of the judged steps, and the error fell by less than `stall_ratio`
(error now > stall_ratio x error window_s ago). The law keeps asking that joint to go on
through its limit: only turning it some other way can help.

Unwinding helps a revolute joint whose range spans more than 2 pi: turned by 2 pi away from the
limit the arm is in the same pose, with room to go on the way the law asks. It cannot help a
joint whose turn would leave its range, one already unwound that blocks again (the law wants it
back), or once the run's unwinds are spent.
"""

from __future__ import annotations

import collections
import math
from dataclasses import dataclass

import numpy as np

HELD_FRACTION = 0.9  # steps of the window the joint must have been held: a dither may free it a step or two
TURN = 2.0 * math.pi


@dataclass(frozen=True)
class Blocked:
    """A joint at its limit blocking the run. joint: its index in q; limit_rad: the hard limit it
    is at; side: "lower" or "upper"; error_px: the error now."""

    joint: int
    position_rad: float
    limit_rad: float
    side: str
    error_px: float
    held_s: float

    def describe(self) -> str:
        return (f"joint {self.joint + 1} (q[{self.joint}]) at its {self.side} limit: "
                f"q = {self.position_rad:.3f} rad, limit {self.limit_rad:.3f} rad")

    def as_dict(self) -> dict:
        return dict(self.__dict__)


def limit_note(joints: tuple[int, ...], q: np.ndarray, hard_limits: np.ndarray) -> str | None:
    """'joint 6 at -6.263 rad, limit -6.283': the joints the guard is holding back, for the progress line."""
    if not joints:
        return None
    parts = []
    for j in joints:
        lower, upper = hard_limits[j]
        limit = lower if abs(q[j] - lower) <= abs(q[j] - upper) else upper
        parts.append(f"joint {j + 1} at {q[j]:.3f} rad, limit {limit:.3f}")
    return "; ".join(parts)


class BlockDetector:
    def __init__(self, window_s: float, stall_ratio: float, hard_limits: np.ndarray):
        self.window_s, self.stall_ratio = window_s, stall_ratio
        self.hard_limits = np.asarray(hard_limits, float)
        self._steps: collections.deque[tuple[float, float, tuple[int, ...]]] = collections.deque()

    def update(self, now: float, error: float, limited: tuple[int, ...], q: np.ndarray | None) -> Blocked | None:
        """Add the step judged at `now`; the joint blocking the run, or None."""
        steps = self._steps
        steps.append((now, error, limited))
        while len(steps) > 1 and now - steps[1][0] >= self.window_s:
            steps.popleft()  # keep one step at least window_s old: the error to compare with
        t_first, error_then, _ = steps[0]
        if q is None or not limited or now - t_first < self.window_s or not np.isfinite(error):
            return None
        if error <= self.stall_ratio * error_then:
            return None
        counts = collections.Counter(j for _, _, held in steps for j in held)
        joint, held = counts.most_common(1)[0]
        if held < HELD_FRACTION * len(steps):
            return None
        lower, upper = self.hard_limits[joint]
        side = "lower" if abs(q[joint] - lower) <= abs(q[joint] - upper) else "upper"
        return Blocked(joint, float(q[joint]), float(lower if side == "lower" else upper), side, float(error),
                       float(now - t_first))

    def clear(self) -> None:
        self._steps.clear()


def unwind_turn(blocked: Blocked, hard_limits: np.ndarray, margin_rad: float) -> tuple[float | None, str]:
    """The turn (+-2 pi, rad) that takes the blocked joint away from its limit, or None and why not."""
    lower, upper = np.asarray(hard_limits, float)[blocked.joint]
    if not (np.isfinite(lower) and np.isfinite(upper)) or upper - lower <= TURN:
        return None, f"its range [{lower:.3f}, {upper:.3f}] rad spans no more than 2 pi"
    turn = TURN if blocked.side == "lower" else -TURN
    target = blocked.position_rad + turn
    if not lower + margin_rad <= target <= upper - margin_rad:
        return None, f"turned by 2 pi it would be at {target:.3f} rad, outside [{lower:.3f}, {upper:.3f}] rad"
    return turn, ""
