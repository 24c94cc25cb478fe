"""ProjectedPoints: the feature stage of the projection backend: it reads the measured points a
projected_camera frame carries (frame_codec.py), as white_blobs reads the dots of a rendered one."""

from __future__ import annotations

from pydantic import Field

from uvs_core.errors import DeviceError
from uvs_core.records import Features, Frame
from uvs_core.stages import FeatureExtractor, Needs, StageConfig

from . import frame_codec


class ProjectedPoints(FeatureExtractor):
    """Features of the `count` dots a projected_camera measured, labelled as white_blobs labels
    them (dot 1 the large one); a lost dot is NaN with the camera's reason."""

    name = "projected_points"
    needs = (Needs("camera", types=("projected_camera",), why="it reads the points projected_camera puts in "
                   "its frames"),)

    class Config(StageConfig):
        count: int = Field(default=4, ge=1, le=64, description="dots expected (projected_camera's target has 4)")

    def __init__(self, config=None):
        super().__init__(config)
        self._seq = 0

    @property
    def n_points(self) -> int:
        return self.config.count

    def reset(self) -> None:
        """Nothing to forget: every frame is measured afresh."""

    def extract(self, frame: Frame) -> Features:
        try:
            f, valid, reason = frame_codec.decode(frame.image)
        except ValueError as exc:
            raise DeviceError(f"projected_points: frame {frame.seq}: {exc}; it reads only projected_camera frames, "
                              "and camera faults that paint pixels (noise, brightness, blur, occluder, distractor) "
                              "have no pixels to paint there") from None
        if valid.size != self.config.count:
            raise DeviceError(f"projected_points: the frame holds {valid.size} points, features.count is "
                              f"{self.config.count}")
        self._seq += 1
        return Features(f=f, valid=valid, timestamp=frame.timestamp, seq=self._seq, frame_seq=frame.seq,
                        lost_reason=reason)
