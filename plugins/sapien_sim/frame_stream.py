"""A simulated camera that streams with latency, as a real one does.

A real camera keeps capturing while earlier frames are still on their way: latency delays each
frame but does not lower the frame rate. Here a capture thread renders back to back (as fast as
the renderer allows) and each frame becomes readable `latency_s` of simulated time after its
capture; read() returns the newest readable frame it has not returned yet. (Rendering on each
read and then waiting out the latency would instead divide the frame rate by 1 + latency/render.)
"""

from __future__ import annotations

import threading
import time
from collections import deque

import numpy as np

from uvs_core.errors import DeviceError

POLL_S = 0.001
# Between two captures: an in-process render holds the world's lock (and the GIL) throughout, so
# back-to-back renders would leave the physics thread almost no turn to step.
CAPTURE_GAP_S = 0.002


class FrameStream:
    def __init__(self, world, latency_s: float, timeout_s: float):
        self.world, self.latency_s, self.timeout_s = world, latency_s, timeout_s
        self._pending: deque[tuple[float, np.ndarray]] = deque()  # (capture sim time, image), oldest first
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._error: BaseException | None = None
        self._thread = threading.Thread(target=self._capture, name="sapien-camera-stream", daemon=True)
        self._thread.start()

    def _capture(self) -> None:
        try:
            while not self._stop.is_set():
                image, captured = self.world.render()
                with self._lock:
                    self._pending.append((captured, image))
                self._stop.wait(CAPTURE_GAP_S)
        except BaseException as exc:  # noqa: BLE001 - raised by the next read()
            self._error = exc

    def read(self) -> tuple[np.ndarray, float]:
        """The newest frame whose latency has passed and that was not returned before:
        (image, capture sim time). Waits up to timeout_s (wall) for one."""
        deadline = time.perf_counter() + self.timeout_s
        while True:
            if self._error is not None:
                raise DeviceError(f"sapien_camera: the capture thread failed: {self._error!r}") from self._error
            frame = self._newest_readable(self.world.sim_time)
            if frame is not None:
                return frame
            if not self.world.physics_thread.running or time.perf_counter() > deadline:
                raise DeviceError(f"sapien_camera: no frame delivered within {self.timeout_s} s "
                                  f"(latency_s {self.latency_s}; realtime simulation stopped or too slow)")
            time.sleep(POLL_S)

    def _newest_readable(self, now: float) -> tuple[np.ndarray, float] | None:
        """Pops the readable frames; returns the newest (older ones are dropped, as from a
        camera's buffer) or None if none is readable yet."""
        with self._lock:
            newest = None
            while self._pending and self._pending[0][0] + self.latency_s <= now:
                newest = self._pending.popleft()
        return None if newest is None else (newest[1], newest[0])

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=10.0)
