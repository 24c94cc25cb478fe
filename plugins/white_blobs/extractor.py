"""The white_blobs feature-extraction stage."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from uvs_core.records import Features, Frame
from uvs_core.stages import FeatureExtractor

from .config import WhiteBlobsConfig
from .labelling import Labeller, Labelling
from .measure import Blob, Detection, as_grey_uint8, detect_blobs


@dataclass(frozen=True)
class BlobReport:
    """Diagnostics of one blob of the last frame; label is 1-based or None."""

    blob: Blob
    label: int | None


@dataclass(frozen=True)
class FrameReport:
    """Diagnostics of the last frame: threshold used, image median, every blob, tracking events."""

    threshold: int
    background: float
    blobs: list[BlobReport]
    relabelled: bool
    tracking: bool


class WhiteBlobs(FeatureExtractor):
    """Centroids of N bright dots on a dark target, labelled by an observable cue and tracked.

    Per frame: grey conversion, a global threshold (fixed or Otsu), 8-connected components,
    area / fill-ratio / aspect gates, then a background-subtracted intensity-weighted centroid
    over a small window around each blob (uses the anti-aliased edge pixels; pixel (i, j) is at
    (j + 0.5, i + 0.5)). Dot 1 is the clearly largest blob, dots 2..N follow counter-clockwise as
    seen on screen (see uvs_plugins.white_blobs.labelling); later frames track the labels by
    nearest neighbour from where a constant image velocity puts them, and check them against the
    cue whenever all N dots are visible.

    Bad scenes are reported in Features.valid / lost_reason (invalid points are NaN); an invalid
    image (dtype, shape, empty, non-finite) raises ValueError.
    """

    name = "white_blobs"
    Config = WhiteBlobsConfig

    def __init__(self, config: WhiteBlobsConfig | None = None):
        super().__init__(config)
        self._labeller = Labeller(self.config)
        self._seq = 0
        self._report: FrameReport | None = None

    @property
    def n_points(self) -> int:
        return self.config.count

    def extract(self, frame: Frame) -> Features:
        grey = as_grey_uint8(frame.image)
        detection = detect_blobs(grey, self.config)
        labelling = self._labeller.label(detection, frame.timestamp)
        self._report = frame_report(detection, labelling, self._labeller.tracking)
        self._seq += 1
        return Features(f=feature_vector(labelling), valid=labelling.valid.copy(), timestamp=frame.timestamp,
                        seq=self._seq, frame_seq=frame.seq,
                        lost_reason="; ".join(labelling.reasons) if not labelling.valid.all() else None)

    def reset(self) -> None:
        self._labeller.reset()

    def diagnostics(self) -> FrameReport | None:
        """What the last extract() saw (None before the first frame)."""
        return self._report


def feature_vector(labelling: Labelling) -> np.ndarray:
    """[u1, v1, ..., uN, vN], NaN for points that are not valid: shape (2N,)."""
    points = np.full((len(labelling.blobs), 2), np.nan)
    for label, blob in enumerate(labelling.blobs):
        if labelling.valid[label] and blob is not None:  # a valid point always has its blob
            points[label] = blob.position
    return points.ravel()


def frame_report(detection: Detection, labelling: Labelling, tracking: bool) -> FrameReport:
    label_of = {id(blob): label + 1 for label, blob in enumerate(labelling.blobs) if blob is not None}
    return FrameReport(detection.threshold, detection.background,
                       [BlobReport(blob, label_of.get(id(blob))) for blob in detection.blobs],
                       labelling.relabelled, tracking)

