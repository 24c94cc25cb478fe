"""Optional camera.avi in the run directory: every frame the features stage saw, MJPG-encoded
(OpenCV's built-in codec, so any cv2.VideoCapture, e.g. the opencv_camera plugin, reads it),
with each frame's capture time in camera.jsonl (a video file has only a frame rate)."""

from __future__ import annotations

import json
import math
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any

import numpy as np

VIDEO_FILE, TIMES_FILE = "camera.avi", "camera.jsonl"


class FrameVideo:
    def __init__(self, path: Path, fps: float):
        self.path, self.fps = Path(path), fps
        self._writer: Any = None  # cv2.VideoWriter, opened on the first frame (its size)
        self._times: IO[str] | None = None
        self.frames = 0

    def write(self, image: np.ndarray, timestamp: float) -> None:
        import cv2
        if image.ndim == 2:
            image = cv2.cvtColor(image, cv2.COLOR_GRAY2BGR)
        if self._writer is None:
            height, width = image.shape[:2]
            self._writer = cv2.VideoWriter(str(self.path), cv2.VideoWriter.fourcc(*"MJPG"), self.fps, (width, height))
            if not self._writer.isOpened():
                raise OSError(f"cannot write video {self.path}")
            self._times = open(self.path.with_name(TIMES_FILE), "w", buffering=1)
        self._writer.write(image)
        assert self._times is not None
        self._times.write(json.dumps({"frame": self.frames, "t": timestamp}) + "\n")
        self.frames += 1

    def close(self) -> None:
        if self._writer is not None:
            self._writer.release()
            self._writer = None
        if self._times is not None:
            self._times.close()
            self._times = None


def read_video(run_dir: Path) -> Iterator[tuple[int, float | None, np.ndarray]]:
    """(frame index, capture time or None, BGR image) of each frame of a run's camera.avi, in
    order; the time is None for frames camera.jsonl lacks (runs recorded before it existed, or
    cut short by a crash). Yields nothing when the run has no video."""
    import cv2
    run_dir = Path(run_dir)
    if not (run_dir / VIDEO_FILE).exists():
        return
    times: dict[int, float] = {}
    if (run_dir / TIMES_FILE).exists():
        for line in (run_dir / TIMES_FILE).read_text().splitlines():
            try:
                entry = json.loads(line)
            except json.JSONDecodeError:  # a last line cut short by a crash
                break
            if isinstance(entry.get("t"), (int, float)) and math.isfinite(entry["t"]):
                times[int(entry["frame"])] = float(entry["t"])
    capture = cv2.VideoCapture(str(run_dir / VIDEO_FILE))
    try:
        index = 0
        while True:
            ok, image = capture.read()
            if not ok:
                return
            yield index, times.get(index), image
            index += 1
    finally:
        capture.release()
