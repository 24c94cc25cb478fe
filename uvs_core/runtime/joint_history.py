"""A short history of joint states, to know where the arm was when a frame was captured.

Why: the estimator needs (dq, df) over the *same* interval. A frame shows the arm as it was at
its capture time, which lies in the past by the camera's latency (exposure, transfer, rendering)
when the feature thread gets it. Pairing the frame with whatever the arm reports then would add
the motion made during that latency to dq but not to df, so every increment would be skewed by
a latency-dependent amount that changes with the commanded velocity (worst while the arm speeds
up or slows down) and the Kalman filter would fit that skew into J_hat. Interpolating the joint
state at the capture timestamp from states sampled before and after it keeps dq and df
consistent; between samples a few milliseconds apart the motion is close to linear.
"""

from __future__ import annotations

import threading
from collections import deque
from dataclasses import dataclass

import numpy as np

from ..records import JointState


@dataclass(frozen=True)
class PairedJoints:
    """The joint state at a requested time and how it was obtained.

    how : "interpolated" (between two samples), "exact" (a sample at that time), "after_newest"
        (later than every sample: the newest is used), "before_oldest" (older than the history:
        the oldest is used)
    """

    state: JointState
    how: str


class JointHistory:
    """Joint states in time order, bounded (a ring buffer); thread-safe."""

    def __init__(self, capacity: int = 512):
        self._samples: deque[JointState] = deque(maxlen=capacity)
        self._lock = threading.Lock()

    def add(self, state: JointState) -> None:
        """Append a sample; one not newer than the newest (a reordered reply) is ignored, so the
        history stays sorted."""
        with self._lock:
            if self._samples and state.timestamp <= self._samples[-1].timestamp:
                return
            self._samples.append(state)

    def clear(self) -> None:
        """Forget every sample (after a pause: the arm moved meanwhile without being sampled)."""
        with self._lock:
            self._samples.clear()

    def __len__(self) -> int:
        with self._lock:
            return len(self._samples)

    def state_at(self, t: float) -> JointState:
        """The joint state at time t (see at()); the history must not be empty."""
        paired = self.at(t)
        assert paired is not None, "the history is empty"
        return paired.state

    def at(self, t: float) -> PairedJoints | None:
        """The joint state at time t (same clock as the samples' timestamps); None when empty."""
        with self._lock:
            if not self._samples:
                return None
            newest, oldest = self._samples[-1], self._samples[0]
            if t >= newest.timestamp:
                return PairedJoints(newest, "exact" if t == newest.timestamp else "after_newest")
            if t < oldest.timestamp:
                return PairedJoints(oldest, "before_oldest")
            # Capture times are recent, so search from the newest end.
            index = len(self._samples) - 1
            while self._samples[index - 1].timestamp > t:
                index -= 1
            before, after = self._samples[index - 1], self._samples[index]
        if t == before.timestamp:
            return PairedJoints(before, "exact")
        return PairedJoints(interpolate(before, after, t), "interpolated")


def interpolate(before: JointState, after: JointState, t: float) -> JointState:
    """Linear interpolation of q and q_dot between two samples (before.timestamp < t < after.timestamp)."""
    weight = (t - before.timestamp) / (after.timestamp - before.timestamp)
    q = before.q + weight * (np.asarray(after.q) - before.q)
    q_dot = before.q_dot + weight * (np.asarray(after.q_dot) - before.q_dot)
    return JointState(q=q, q_dot=q_dot, timestamp=t, seq=after.seq)
