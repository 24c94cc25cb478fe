"""The markers feature-extraction stage."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from uvs_core.records import Features, Frame
from uvs_core.stages import FeatureExtractor

from ..white_blobs.measure import as_grey_uint8
from .config import MarkersConfig
from .detect import Sighting, detect, half_window_px, refine, region_around, threshold_window_for

CORNERS = 4


@dataclass(frozen=True)
class MarkersReport:
    """What the last frame showed: where the markers were looked for ("windows": the box around
    the tracked markers, or the "full" frame), the ids of the target decoded, the other ids in
    view (ignored), and the refinement window's half side per target marker found (px)."""

    search: str
    found: list[int]
    ignored: list[int]
    half_windows: dict[int, int]


@dataclass(frozen=True)
class Assembled:
    f: np.ndarray
    valid: np.ndarray
    reasons: list[str]
    report: MarkersReport


class Markers(FeatureExtractor[MarkersConfig]):
    """The corners of fiducial markers (AprilTag, ArUco) of one cv2.aruco dictionary.

    Feature vector: for each id of `ids` in ascending order, its corners 0-3 (top-left, top-right,
    bottom-right, bottom-left of the printed marker), [u, v] each: 8 numbers per marker. A marker
    carries its identity, so nothing is labelled by tracking: each frame's corners are those of the
    marker decoded with that id. Not found, decoded twice, or a corner at the image border (the
    marker may be cut by it): those corners are lost with the reason, never guessed. While every
    marker is found, the next frame is searched only in the box around them (`track_in_windows`),
    and each corner is refined from where it was; the full frame whenever that box does not show
    them all.
    """

    name = "markers"

    def __init__(self, config: MarkersConfig | None = None):
        super().__init__(config)
        self._ids = self.config.sorted_ids
        self._seq = 0
        self._last_corners: np.ndarray | None = None  # (4 k, 2) px of the last frame where all were found
        self._last_found: dict[int, tuple[np.ndarray, np.ndarray]] = {}  # id: (detected, refined) corners
        self._report: MarkersReport | None = None

    @property
    def n_points(self) -> int:
        return CORNERS * len(self._ids)

    def extract(self, frame: Frame) -> Features:
        grey = as_grey_uint8(frame.image, self.name)
        search, sightings = "windows", self._search_window(grey)
        if sightings is None:
            search, sightings = "full", detect(grey, self.config.dictionary)
        out = self._assemble(grey, sightings, search)
        self._last_corners = out.f.reshape(-1, 2).copy() if out.valid.all() else None
        self._report = out.report
        self._seq += 1
        return Features(f=out.f, valid=out.valid, timestamp=frame.timestamp, seq=self._seq, frame_seq=frame.seq,
                        lost_reason="; ".join(out.reasons) if out.reasons else None)

    def _search_window(self, grey: np.ndarray) -> list[Sighting] | None:
        """The markers decoded in the box around where they were, or None when that box does not
        show each of them exactly once (then the full frame is searched)."""
        if not self.config.track_in_windows or self._last_corners is None:
            return None
        corners = self._last_corners
        size = float(np.ptp(corners, axis=0).max())
        height, width = grey.shape
        x0, y0, x1, y1 = region_around(corners, self.config.track_margin_px + size / 4, width, height)
        window = threshold_window_for(corners, self.config.dictionary)  # one scale: the markers' size is known
        sightings = detect(np.ascontiguousarray(grey[y0:y1, x0:x1]), self.config.dictionary, (x0, y0), window)
        seen = [s.marker_id for s in sightings]
        return sightings if all(seen.count(i) == 1 for i in self._ids) else None

    def _assemble(self, grey: np.ndarray, sightings: list[Sighting], search: str) -> Assembled:
        height, width = grey.shape
        f = np.full(2 * self.n_points, np.nan)
        valid = np.zeros(self.n_points, dtype=bool)
        reasons: list[str] = []
        half_windows: dict[int, int] = {}
        for k, marker_id in enumerate(self._ids):
            mine = [s for s in sightings if s.marker_id == marker_id]
            if len(mine) != 1:
                reasons.append(f"marker {marker_id} not found" if not mine else
                               f"marker {marker_id} seen {len(mine)} times: which is the target's is unknown")
                continue
            corners = mine[0].corners
            half = half_window_px(corners, self.config.dictionary, self.config.refine_window_cells)
            half_windows[marker_id] = half
            reach = max(self.config.border_margin_px, half + 1 if self.config.refine else 0)
            inside = ((corners[:, 0] >= reach) & (corners[:, 0] <= width - reach)
                      & (corners[:, 1] >= reach) & (corners[:, 1] <= height - reach))
            found = corners
            if self.config.refine:
                corners = self._refined(grey, marker_id, found, half, search)
            wandered = np.linalg.norm(corners - found, axis=1) > half  # no corner where the detector put one
            for c in range(CORNERS):
                if not inside[c]:
                    reasons.append(f"marker {marker_id} corner {c} at ({found[c, 0]:.1f}, {found[c, 1]:.1f}) is "
                                   f"within {reach} px of the image border: the marker may be cut by it")
                elif wandered[c]:
                    reasons.append(f"marker {marker_id} corner {c}: the refinement left its {half} px window")
            inside &= ~wandered
            rows = slice(CORNERS * k, CORNERS * (k + 1))
            valid[rows] = inside
            f[2 * CORNERS * k:2 * CORNERS * (k + 1)] = np.where(inside[:, None], corners, np.nan).ravel()
        found = sorted({s.marker_id for s in sightings if s.marker_id in self._ids})
        ignored = sorted({s.marker_id for s in sightings if s.marker_id not in self._ids})
        return Assembled(f, valid, reasons, MarkersReport(search, found, ignored, half_windows))

    def _refined(self, grey: np.ndarray, marker_id: int, found: np.ndarray, half: int, search: str) -> np.ndarray:
        """The marker's corners refined. Tracked from the last frame, the refinement starts where
        its corners were then, moved as the detector's moved: the detector's own offset (~1 px)
        cancels, so one pass starts about as near as a second pass from the detector's corners
        would (the rendered frames' accuracy of both: benchmarks/marker_accuracy.py)."""
        last = self._last_found.get(marker_id) if search == "windows" else None
        if last is None:
            refined = refine(grey, found, half)
        else:
            refined = refine(grey, last[1] + (found - last[0]), half, passes=1)
        self._last_found[marker_id] = (found, refined)
        return refined

    def reset(self) -> None:
        self._last_corners = None
        self._last_found = {}

    def diagnostics(self) -> MarkersReport | None:
        """What the last extract() saw (None before the first frame)."""
        return self._report
