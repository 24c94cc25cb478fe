"""Real-time OS priority for the threads whose timing matters (the controller, the arm I/O).

On a small, busy machine the kernel may let a ready thread wait for a core; SCHED_FIFO runs it
as soon as it wakes (measurements in docs/realtime.md). It needs root or CAP_SYS_NICE (or an
rtprio limit); without them the thread keeps normal priority and the timing report says why.
Every tick of these threads is short and bounded, so a FIFO priority cannot starve the machine.
"""

from __future__ import annotations

import logging
import os

from .periodic import ThreadStats

log = logging.getLogger("uvs")

# Above the default of kernel threads' (50 for threaded IRQs) would be rude; well above 0 is enough.
CONTROLLER_PRIORITY = 20
ARM_PRIORITY = 19


def raise_to_fifo(priority: int) -> str | None:
    """Give the calling thread SCHED_FIFO at `priority`; None on success, else why not."""
    if not hasattr(os, "sched_setscheduler"):
        return "this OS has no sched_setscheduler"
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))  # 0: the calling thread on Linux
    except OSError as exc:
        return f"SCHED_FIFO refused ({exc.strerror}); run as root, or grant CAP_SYS_NICE or an rtprio limit"
    return None


def raise_thread_priority(stats: ThreadStats, priority: int) -> None:
    """raise_to_fifo for the calling thread, noted in its stats (and warned once for the controller:
    the threads restart after each re-probe)."""
    refused, first_time = raise_to_fifo(priority), stats.os_priority == "normal"
    stats.os_priority = f"normal: {refused}" if refused else f"SCHED_FIFO {priority}"
    if refused and first_time and stats.name == "controller":
        log.warning("realtime: the controller thread runs at normal priority: %s", refused)
