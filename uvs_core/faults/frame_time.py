"""Time on the frames' clock, where the faults that last are timed."""

from __future__ import annotations

# Timestamps such as k * period, summed in floating point, are equal within this: a fault that
# lasts 0.2 s at 50 frames/s covers 10 frames, not 11 when 0.1 + 0.2 > 0.3.
CLOCK_TOLERANCE_S = 1e-9


def reached(t: float, when: float) -> bool:
    """Whether the frame time t is at or after `when`."""
    return t >= when - CLOCK_TOLERANCE_S
