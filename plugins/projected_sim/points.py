"""ProjectedPoints: the feature stage of the projection backend: it reads the measured points a
projected_camera frame carries (frame_codec.py), as white_blobs reads the dots of a rendered one."""

from __future__ import annotations

import numpy as np
from pydantic import Field

from uvs_core.errors import DeviceError
from uvs_core.records import Features, Frame
from uvs_core.stages import FeatureExtractor, Needs, StageConfig

from . import frame_codec


class ProjectedPointsConfig(StageConfig):
    count: int = Field(default=4, ge=1, le=64, description="dots expected (projected_camera's target has 4)")


class ProjectedPoints(FeatureExtractor[ProjectedPointsConfig]):
    """Features of the `count` dots a projected_camera measured, labelled as white_blobs labels
    them (dot 1 the large one); a lost dot is NaN with the camera's reason."""

    name = "projected_points"
    needs = (Needs("camera", types=("projected_camera",), why="it reads the points projected_camera puts in "
                   "its frames"),)

    def __init__(self, config=None):
        super().__init__(config)
        self._seq = 0

    @property
    def n_points(self) -> int:
        return self.config.count

    def reset(self) -> None:
        """Nothing to forget: every frame is measured afresh."""

    def extract(self, frame: Frame) -> Features:
        image = frame.image
        if image.ndim != 2 or image.dtype != np.uint8:
            raise ValueError(f"projected_points: expected the (H, W) uint8 image of a projected_camera frame, got "
                             f"shape {image.shape}, dtype {image.dtype}")
        self._seq += 1
        try:
            f, valid, reason = frame_codec.decode(image)
        except ValueError as exc:  # every point lost, with the reason: never a guess
            n = self.config.count
            return Features(f=np.full(2 * n, np.nan), valid=np.zeros(n, bool), timestamp=frame.timestamp,
                            seq=self._seq, frame_seq=frame.seq,
                            lost_reason=f"projected_points: frame {frame.seq}: {exc}; it reads only projected_camera "
                                        "frames, and camera faults that paint pixels (noise, brightness, blur, "
                                        "occluder, distractor) have no pixels to paint there")
        if valid.size != self.config.count:
            raise DeviceError(f"projected_points: the frame holds {valid.size} points, features.count is "
                              f"{self.config.count}")
        return Features(f=f, valid=valid, timestamp=frame.timestamp, seq=self._seq, frame_seq=frame.seq,
                        lost_reason=reason)
