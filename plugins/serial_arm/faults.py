"""Faults the arm emulator can inject into what it sends, counted so tests can compare what was
injected with what the host detected."""

from __future__ import annotations

import random
from dataclasses import dataclass

from . import protocol as proto


@dataclass(frozen=True)
class Faults:
    drop_p: float = 0.0  # each byte the arm sends is lost with this probability
    corrupt_p: float = 0.0  # each reply gets one bit flipped (after the start bytes) with this probability
    delay_s: float = 0.0  # extra wait before each reply
    disconnect_after_s: float | None = None  # close the pty this long after opening (an unplugged cable)
    seed: int | None = None

    def __post_init__(self):
        for name in ("drop_p", "corrupt_p"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"{name} must be a probability in [0, 1], got {getattr(self, name)}")
        if self.delay_s < 0:
            raise ValueError(f"delay_s must be >= 0, got {self.delay_s}")


class FaultInjector:
    def __init__(self, faults: Faults):
        self.faults = faults
        self.replies_corrupted = 0
        self.bytes_dropped = 0
        self._rng = random.Random(faults.seed)

    def damage(self, frame: bytes) -> bytes:
        """The frame as the host will receive it."""
        damaged = bytearray(frame)
        if self.faults.corrupt_p and self._rng.random() < self.faults.corrupt_p:
            # One bit anywhere the CRC covers (length, type, seq, payload, CRC itself): the CRC
            # catches every single-bit error. A flipped start byte would only look like garbage.
            bit = self._rng.randrange(len(proto.SOF) * 8, len(damaged) * 8)
            damaged[bit // 8] ^= 1 << (bit % 8)
            self.replies_corrupted += 1
        if self.faults.drop_p:
            kept = bytes(b for b in damaged if self._rng.random() >= self.faults.drop_p)
            self.bytes_dropped += len(damaged) - len(kept)
            return kept
        return bytes(damaged)
