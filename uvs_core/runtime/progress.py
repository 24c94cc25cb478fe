"""Live progress on the terminal: one line rewritten in place on a TTY, a line every few seconds
otherwise (logs, CI)."""

from __future__ import annotations

import sys
import time


class Progress:
    def __init__(self, enabled: bool = True, stream=None):
        self.enabled = enabled
        self.stream = stream or sys.stderr
        self.tty = hasattr(self.stream, "isatty") and self.stream.isatty()
        self.interval_s = 0.1 if self.tty else 2.0
        self._last_print = 0.0
        self._start = time.perf_counter()
        self._line = ""
        self._limits_note: str | None = None

    def note_limits(self, note: str | None) -> None:
        """The joints the guard holds at their limits this step (None: none), shown with the next line."""
        self._limits_note = note

    def start(self) -> None:
        self._start = time.perf_counter()

    def event(self, text: str) -> None:
        """A line of its own for something the run did (a re-probe), whatever the interval."""
        if not self.enabled:
            return
        self.stream.write(("\r" + " " * 110 + "\r" if self.tty else "") + text + "\n")
        self.stream.flush()

    def update(self, step: int, sim_t: float, error: float, true_error: float | None, reason: str | None) -> None:
        if not self.enabled:
            return
        now = time.perf_counter()
        if now - self._last_print < self.interval_s:
            return
        self._last_print = now
        rate = step / max(now - self._start, 1e-9)
        truth = f"  true {true_error:9.4f} px" if true_error is not None else ""
        note = f"  [{reason}]" if reason else f"  [{self._limits_note}]" if self._limits_note else ""
        self._line = f"step {step:6d}  t {sim_t:7.2f} s  error {error:9.4f} px{truth}  {rate:6.1f} steps/s{note}"
        if self.tty:
            self.stream.write("\r" + self._line[:150].ljust(110))
        else:
            self.stream.write(self._line + "\n")
        self.stream.flush()

    def done(self) -> None:
        if self.enabled and self.tty and self._line:
            self.stream.write("\n")
            self.stream.flush()
