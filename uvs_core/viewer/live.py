"""LiveView: the run's RunObserver for `uvs run --view`. The run only puts each row and frame in
a bounded queue (never blocking: when the queue is full the item is dropped and counted); a
thread of its own takes them out and logs them to rerun. That thread keeps the normal priority:
it holds the GIL while it logs, and a thread the OS keeps off the CPU while holding the GIL
would make the controller wait for it (priority inversion). So rerun
never runs on the control thread, and a slow viewer or encoder costs frames in the view, not
deadlines in the loop."""

from __future__ import annotations

import logging
import queue
import threading
import time
from dataclasses import dataclass, field
from typing import Any

from ..records import Frame
from .logger import RecordLogger

log = logging.getLogger("uvs")

QUEUE_CAPACITY = 256  # ~2.5 s of rows and frames at 50 Hz each
CLOSE_TIMEOUT_S = 30.0  # to log what is still queued when the run ends
_DONE = object()


@dataclass
class ViewStats:
    """What the logging thread did, per kind of item ("row", "frame")."""

    logged: dict[str, int] = field(default_factory=lambda: {"row": 0, "frame": 0})
    dropped: dict[str, int] = field(default_factory=lambda: {"row": 0, "frame": 0})
    busy_s: dict[str, float] = field(default_factory=lambda: {"row": 0.0, "frame": 0.0})
    error: str | None = None

    @property
    def ms_per_step(self) -> float:
        """The logging thread's CPU time per logged row, frames included, ms."""
        return 1000.0 * sum(self.busy_s.values()) / max(self.logged["row"], 1)

    def line(self) -> str:
        dropped = sum(self.dropped.values())
        text = (f"view: logged {self.logged['row']} steps and {self.logged['frame']} frames, "
                f"{self.ms_per_step:.2f} ms CPU per step on the logging thread; dropped (queue full): {dropped}")
        if dropped:
            text += f" ({self.dropped['row']} steps, {self.dropped['frame']} frames)"
        return text + (f"; logging stopped: {self.error}" if self.error else "")


class LiveView:
    """A RunObserver that logs to `logger` from its own thread. Use as a context manager, or
    call close() to log what is still queued and stop the thread."""

    def __init__(self, logger: RecordLogger, capacity: int = QUEUE_CAPACITY):
        self.logger = logger
        self.stats = ViewStats()
        self._queue: queue.Queue[Any] = queue.Queue(capacity)
        self._frames = 0  # index of the next frame: counts dropped ones too, as camera.avi does
        self._thread = threading.Thread(target=self._drain, name="uvs-view", daemon=True)
        self._thread.start()

    # ----- RunObserver: called by the run, must return at once ------------------------------------
    def row(self, row: dict) -> None:
        self._offer("row", row)

    def frame(self, frame: Frame) -> None:
        self._offer("frame", (self._frames, frame.timestamp, frame.image))
        self._frames += 1

    def _offer(self, kind: str, item: Any) -> None:
        try:
            self._queue.put_nowait((kind, item))
        except queue.Full:
            self.stats.dropped[kind] += 1

    # ----- the logging thread -------------------------------------------------------------------------
    def _drain(self) -> None:
        while (entry := self._queue.get()) is not _DONE:
            if self.stats.error is not None:
                continue  # logging failed: keep emptying the queue so the run never notices
            kind, item = entry
            started = time.thread_time()  # CPU time: waiting for the GIL is not the view's cost
            try:
                if kind == "row":
                    self.logger.row(item)
                else:
                    self.logger.frame(*item)
            except Exception as exc:  # noqa: BLE001 - the view must never stop the run
                self.stats.error = f"{type(exc).__name__}: {exc}"
                log.error("view: logging failed, the view stops here: %s", self.stats.error)
                continue
            self.stats.busy_s[kind] += time.thread_time() - started
            self.stats.logged[kind] += 1

    def close(self) -> None:
        if self._thread.is_alive():
            try:
                self._queue.put(_DONE, timeout=CLOSE_TIMEOUT_S)
            except queue.Full:
                pass
            self._thread.join(CLOSE_TIMEOUT_S)
        if self._thread.is_alive():
            log.warning("view: the logging thread did not finish within %.0f s", CLOSE_TIMEOUT_S)

    def __enter__(self) -> LiveView:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()
