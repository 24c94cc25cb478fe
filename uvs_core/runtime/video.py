"""Optional camera.avi in the run directory: every frame the features stage saw, MJPG-encoded
(OpenCV's built-in codec, so any cv2.VideoCapture, e.g. the opencv_camera plugin, reads it)."""

from __future__ import annotations

from pathlib import Path

import numpy as np


class FrameVideo:
    def __init__(self, path: Path, fps: float):
        self.path, self.fps = Path(path), fps
        self._writer = None
        self.frames = 0

    def write(self, image: np.ndarray) -> None:
        import cv2
        if image.ndim == 2:
            image = cv2.cvtColor(image, cv2.COLOR_GRAY2BGR)
        if self._writer is None:
            height, width = image.shape[:2]
            self._writer = cv2.VideoWriter(str(self.path), cv2.VideoWriter.fourcc(*"MJPG"), self.fps, (width, height))
            if not self._writer.isOpened():
                raise OSError(f"cannot write video {self.path}")
        self._writer.write(image)
        self.frames += 1

    def close(self) -> None:
        if self._writer is not None:
            self._writer.release()
            self._writer = None
