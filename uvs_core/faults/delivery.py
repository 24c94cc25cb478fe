"""Which frame the faulty camera delivers at a read: a new one, the last one again (a dropped
frame, or nothing newer during a latency spike), the last image stamped as new (a frozen
sensor), or one captured earlier (a latency spike)."""

from __future__ import annotations

import collections
from dataclasses import dataclass
from typing import Literal

import numpy as np

from ..records import Frame
from .config import CameraFaultsConfig
from .frame_time import reached

# Frames kept for latency spikes, whatever the frame rate: a bound on the memory held.
MAX_BUFFERED_FRAMES = 256


@dataclass(frozen=True)
class Delivery:
    """repeat: deliver the last frame unchanged (same seq and timestamp); frozen: the last
    image, with `timestamp` and a new seq; new: `source`'s image through the image faults,
    with `source.timestamp` and a new seq. `fault`: the fault responsible, if any."""

    kind: Literal["repeat", "frozen", "new"]
    source: Frame
    fault: str | None = None


class FrameDelivery:
    def __init__(self, config: CameraFaultsConfig, rngs: dict[str, np.random.Generator]):
        self.drop, self.freeze, self.latency = config.drop, config.freeze, config.latency
        self.rngs = rngs
        self.frozen_left = 0
        self.spike_until: float | None = None
        self.buffer: collections.deque[Frame] = collections.deque(maxlen=MAX_BUFFERED_FRAMES)

    def choose(self, raw: Frame, last: Frame | None) -> Delivery:
        """The delivery for a read whose camera frame is `raw`; `last` is the frame delivered
        before (None at the first read, which is always delivered as it is). Each fault that is
        on draws at every read, whatever the others did, so that turning one on never moves the
        reads another hits: a freeze or a latency spike runs on while frames are dropped."""
        dropped = self.drop.on and self.rngs["drop"].random() < self.drop.rate
        frozen = self._frozen()
        spike = self._spike(raw.timestamp)
        self._remember(raw)
        if last is None:
            return Delivery("new", raw)
        if dropped:
            return Delivery("repeat", last, "drop")
        if frozen:
            return Delivery("frozen", raw, "freeze")
        if spike:
            return self._late(raw, last)
        return Delivery("new", raw)

    def _frozen(self) -> bool:
        """Whether the sensor is frozen at this read (a freeze starts, or one goes on)."""
        if not self.freeze.on:
            return False
        if self.frozen_left == 0 and self.rngs["freeze"].random() < self.freeze.rate:
            self.frozen_left = self.freeze.frames
        if self.frozen_left == 0:
            return False
        self.frozen_left -= 1
        return True

    def _spike(self, now: float) -> bool:
        """Whether a latency spike is on at `now` (one ends, or starts)."""
        if not self.latency.on:
            return False
        if self.spike_until is not None and reached(now, self.spike_until):
            self.spike_until = None
        if self.spike_until is None and self.rngs["latency"].random() < self.latency.rate:
            self.spike_until = now + self.latency.duration_s
        return self.spike_until is not None

    def _late(self, raw: Frame, last: Frame) -> Delivery:
        """During a spike: the newest frame captured delay_s ago, or the last one again."""
        now = raw.timestamp
        arrived = [frame for frame in self.buffer if reached(now - self.latency.delay_s, frame.timestamp)]
        if not arrived or arrived[-1].timestamp <= last.timestamp:
            return Delivery("repeat", last, "latency")  # nothing newer has arrived yet
        return Delivery("new", arrived[-1], "latency")

    def _remember(self, raw: Frame) -> None:
        """Keep the frames a spike may still deliver: those of the last delay_s, and one before."""
        if not self.latency.on:
            return
        self.buffer.append(raw)
        horizon = raw.timestamp - self.latency.delay_s
        while len(self.buffer) > 1 and reached(horizon, self.buffer[1].timestamp):
            self.buffer.popleft()
