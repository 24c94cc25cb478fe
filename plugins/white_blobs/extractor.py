"""The white_blobs feature-extraction stage."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from uvs_core.records import Features, Frame
from uvs_core.stages import FeatureExtractor

from .config import WhiteBlobsConfig
from .labelling import Labeller, Labelling
from .measure import Blob, Detection, as_grey_uint8, detect_blobs
from .windows import detect_in_windows, seed_pixel, window_around


@dataclass(frozen=True)
class BlobReport:
    """Diagnostics of one blob of the last frame; label is 1-based or None."""

    blob: Blob
    label: int | None


@dataclass(frozen=True)
class FrameReport:
    """Diagnostics of the last frame: threshold used, image median, every blob, tracking events,
    and where the dots were looked for ("windows" around the tracked dots, or the "full" frame)."""

    threshold: int
    background: float
    blobs: list[BlobReport]
    relabelled: bool
    tracking: bool
    search: str


class WhiteBlobs(FeatureExtractor[WhiteBlobsConfig]):
    """Centroids of N bright dots on a dark target, labelled by an observable cue and tracked.

    Per frame: grey conversion, a global threshold (fixed or Otsu), 8-connected components,
    area / fill-ratio / aspect gates, then a background-subtracted intensity-weighted centroid
    over a small window around each blob (uses the anti-aliased edge pixels; pixel (i, j) is at
    (j + 0.5, i + 0.5)). Dot 1 is the clearly largest blob, dots 2..N follow counter-clockwise as
    seen on screen (see uvs_plugins.white_blobs.labelling); later frames track the labels by
    nearest neighbour from where a constant image velocity puts them, and check them against the
    cue whenever all N dots are visible. While all N are tracked, only windows around where they
    are expected are searched (see uvs_plugins.white_blobs.windows), at the threshold of the last
    full-frame search; the full frame is searched to acquire, to re-acquire a lost dot, and
    whenever the windows do not find every dot.

    A hidden dot is reported invalid on its own (the others keep their measured, unbiased
    centroids; the runtime decides what a partial view means for the arm) and gets its own label
    back when it reappears where the other dots put it.

    Bad scenes are reported in Features.valid / lost_reason (invalid points are NaN); an invalid
    image (dtype, shape, empty, non-finite) raises ValueError.
    """

    name = "white_blobs"

    def __init__(self, config: WhiteBlobsConfig | None = None):
        super().__init__(config)
        self._labeller = Labeller(self.config)
        self._seq = 0
        self._report: FrameReport | None = None
        self._last_frame: tuple[Detection, Labelling, bool, str] | None = None  # made a report when asked
        self._levels: tuple[int, float] | None = None  # threshold and image median of the last full search

    @property
    def n_points(self) -> int:
        return self.config.count

    def extract(self, frame: Frame) -> Features:
        grey = as_grey_uint8(frame.image)
        search, (detection, labelling) = "windows", self._track_in_windows(grey, frame.timestamp)
        if labelling is None or detection is None:
            search, detection = "full", detect_blobs(grey, self.config)
            self._levels = (detection.threshold, detection.background)
            labelling = self._labeller.propose(detection, frame.timestamp)
        self._labeller.accept(labelling, frame.timestamp)
        self._report, self._last_frame = None, (detection, labelling, self._labeller.tracking, search)
        self._seq += 1
        return Features(f=feature_vector(labelling), valid=labelling.valid.copy(), timestamp=frame.timestamp,
                        seq=self._seq, frame_seq=frame.seq,
                        lost_reason="; ".join(labelling.reasons) if not labelling.valid.all() else None)

    def _track_in_windows(self, grey: np.ndarray, timestamp: float) -> tuple[Detection | None, Labelling | None]:
        """The frame labelled from windows around the tracked dots, or (None, None) where only the
        full frame will do: not all dots tracked, a window refused, or a dot not found in them."""
        if not (self.config.track_in_windows and self._labeller.tracking_all and self._levels):
            return None, None
        height, width = grey.shape
        expected, last = self._labeller.expected(timestamp), self._labeller.last_blobs()
        reach = self.config.track_max_jump_px + self.config.window_margin_px + 2
        regions = [(window_around(position, max(last[label].bbox[2:]) / 2 + reach, width, height),
                    [seed_pixel(position)]) for label, position in expected.items()]
        detection = detect_in_windows(grey, regions, *self._levels, self.config)
        if detection is None:
            return None, None
        labelling = self._labeller.propose(detection, timestamp)
        if not labelling.valid.all() or labelling.relabelled:
            return None, None
        return detection, labelling

    def reset(self) -> None:
        self._labeller.reset()
        self._levels = None

    def diagnostics(self) -> FrameReport | None:
        """What the last extract() saw (None before the first frame)."""
        if self._report is None and self._last_frame is not None:
            self._report = frame_report(*self._last_frame)
        return self._report


def feature_vector(labelling: Labelling) -> np.ndarray:
    """[u1, v1, ..., uN, vN], NaN for points that are not valid: shape (2N,)."""
    nan = float("nan")
    return np.array([(blob.u, blob.v) if valid and blob is not None else (nan, nan)  # a valid point has its blob
                     for valid, blob in zip(labelling.valid.tolist(), labelling.blobs, strict=True)]).ravel()


def frame_report(detection: Detection, labelling: Labelling, tracking: bool, search: str) -> FrameReport:
    label_of = {id(blob): label + 1 for label, blob in enumerate(labelling.blobs) if blob is not None}
    return FrameReport(detection.threshold, detection.background,
                       [BlobReport(blob, label_of.get(id(blob))) for blob in detection.blobs],
                       labelling.relabelled, tracking, search)

