"""Finding markers in a grey image and refining their corners.

Coordinates follow uvs_core.records: pixel (row i, col j) is centred at (j + 0.5, i + 0.5).
OpenCV puts pixel centres on whole numbers, so its corners are shifted by half a pixel here.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import cv2
import numpy as np

from .dictionaries import dictionary, marker_cells

MIN_HALF_WINDOW_PX, MAX_HALF_WINDOW_PX = 2, 10


@dataclass(frozen=True)
class Sighting:
    """One marker the detector decoded: its id and its 4 corners (4, 2) px, in the dictionary's
    corner order (0 top-left, 1 top-right, 2 bottom-right, 3 bottom-left as printed)."""

    marker_id: int
    corners: np.ndarray


@lru_cache(maxsize=None)
def detector(name: str, threshold_window_px: int | None = None) -> cv2.aruco.ArucoDetector:
    """The detector of dictionary `name`, without its own corner refinement (refine() does it).
    threshold_window_px: one adaptive-threshold window of this odd side instead of OpenCV's three
    (3, 13 and 23 px: for markers of any size, at three times the cost)."""
    params = cv2.aruco.DetectorParameters()
    params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_NONE
    # OpenCV drops a candidate within 3 px of the image border, which loses a whole tag whose white
    # margin nears it; the extractor loses each corner too near the border itself, with the reason
    params.minDistanceToBorder = 0
    if threshold_window_px is not None:
        params.adaptiveThreshWinSizeMin = params.adaptiveThreshWinSizeMax = threshold_window_px
    return cv2.aruco.ArucoDetector(dictionary(name), params)


def threshold_window_for(corners: np.ndarray, name: str) -> int:
    """An adaptive-threshold window for a marker imaged with these corners (k, 2): about two of its
    cells, so that it always spans an edge between black and white, odd, in [7, 51] px."""
    cell = float(np.ptp(corners, axis=0).max()) / marker_cells(name)
    return min(max(2 * round(cell) + 1, 7), 51)


def detect(grey: np.ndarray, name: str, origin: tuple[int, int] = (0, 0),
           threshold_window_px: int | None = None) -> list[Sighting]:
    """Every marker of dictionary `name` decoded in `grey` (a region of a frame whose top-left
    pixel is the frame's pixel `origin` = (x0, y0)), corners in the frame's px."""
    corners, ids, _ = detector(name, threshold_window_px).detectMarkers(grey)
    if ids is None:
        return []
    shift = np.array([origin[0] + 0.5, origin[1] + 0.5])
    return [Sighting(int(i), np.asarray(c, float).reshape(4, 2) + shift)
            for c, i in zip(corners, ids.ravel(), strict=True)]


def half_window_px(corners: np.ndarray, name: str, window_cells: float) -> int:
    """How far across each side the refinement looks, px, for a marker imaged with these corners
    (4, 2): a fraction of its cell as imaged (the mean side over the cell count), so the profiles
    see the black border cell inside and the white margin outside, never the next cell's edge."""
    sides = np.linalg.norm(corners - np.roll(corners, -1, axis=0), axis=1)
    cell = float(sides.mean()) / marker_cells(name)
    return min(max(round(cell * window_cells), MIN_HALF_WINDOW_PX), MAX_HALF_WINDOW_PX)


def refine(grey: np.ndarray, corners: np.ndarray, half: int, passes: int = 2) -> np.ndarray:
    """The corners (4, 2) px as the intersections of the marker's 4 outer edges, each a straight
    line (perspective keeps it one) fitted to sub-pixel edge points along the side.

    A corner point itself is a poor measurement: anti-aliasing rounds it, and methods that look
    at it (cv2.cornerSubPix) are pulled ~0.15 px inward. The edges hold far more pixels, each
    telling the edge's position across it exactly: along a profile across a box-filtered straight
    step from black b to white w, the edge lies where the area above b, (w - b) times the
    distance to the profile's white end, has been reached.
    """
    height, width = grey.shape
    x0, y0, x1, y1 = region_around(corners, half + 3.0, width, height)
    patch = grey[y0:y1, x0:x1].astype(np.float32)  # only the marker's box is read
    origin = np.array([x0, y0], float)
    for _ in range(passes):
        middles, directions = _edge_lines(patch, corners - origin, half)
        corners = _intersections(middles, directions) + origin
    return corners


PROFILE_STEP_PX = 0.25
ALONG = np.linspace(0.12, 0.88, 24)  # where along a side its profiles are taken (clear of the corners)
MIN_CONTRAST = 10.0  # grey levels between a profile's ends: less is no edge (covered, cut)
NEXT, PREVIOUS = np.array([1, 2, 3, 0]), np.array([3, 0, 1, 2])  # corner i's neighbours around the marker


def _edge_lines(image: np.ndarray, corners: np.ndarray, half: int) -> tuple[np.ndarray, np.ndarray]:
    """(points on, directions of) the 4 straight edges near sides 0-1, 1-2, 2-3, 3-0: (4, 2) each."""
    a, b = corners, corners[NEXT]
    side = b - a
    along = side / np.sqrt((side * side).sum(axis=1))[:, None]
    normal = along[:, ::-1] * (1.0, -1.0)
    outward = np.sign((((a + b) / 2 - corners.mean(axis=0)) * normal).sum(axis=1))
    normal *= outward[:, None]  # from the black border to the white margin
    offsets, offsets32 = _profile_offsets(half)
    bases = a[:, None, :] + ALONG[None, :, None] * side[:, None, :]  # (4, profiles, 2)
    # where each profile samples, shifted by -0.5 px (OpenCV has pixel centres on whole numbers)
    maps = [((bases[..., k] - 0.5).astype(np.float32)[:, :, None]
             + offsets32 * normal[:, k].astype(np.float32)[:, None, None]).reshape(-1, offsets.size) for k in (0, 1)]
    profiles = cv2.remap(image, maps[0], maps[1], cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    profiles = profiles.reshape(4, ALONG.size, offsets.size)
    dark = (profiles[..., 0] + profiles[..., 1]) / 2
    bright = (profiles[..., -2] + profiles[..., -1]) / 2
    contrast = bright - dark
    usable = contrast > MIN_CONTRAST
    level = np.clip((profiles - dark[..., None]) / np.where(usable, contrast, 1.0)[..., None], 0.0, 1.0)
    # trapezoid area of the rise, measured from the white end: the edge's distance from it
    area = PROFILE_STEP_PX * (level.sum(axis=2) - (level[..., 0] + level[..., -1]) / 2)
    edges = bases + (offsets[-1] - area)[..., None] * normal[:, None, :]  # (4, profiles, 2)
    weights = usable.astype(float)
    counts = weights.sum(axis=1)
    fitted = counts >= 4
    middles = np.where(fitted[:, None], (edges * weights[..., None]).sum(axis=1) / np.maximum(counts, 1)[:, None],
                       (a + b) / 2)
    dx, dy = ((edges - middles[:, None, :]) * weights[..., None]).transpose(2, 0, 1)
    sxx, syy, sxy = (dx * dx).sum(axis=1), (dy * dy).sum(axis=1), (dx * dy).sum(axis=1)
    # total least squares: the line along the scatter's major axis (the angle of its 2x2 matrix)
    angle = 0.5 * np.arctan2(2 * sxy, sxx - syy)
    directions = np.where(fitted[:, None], np.column_stack([np.cos(angle), np.sin(angle)]), along)
    return middles, directions


@lru_cache(maxsize=None)
def _profile_offsets(half: int) -> tuple[np.ndarray, np.ndarray]:
    """Where along a profile it is sampled, px from the edge's estimate (float64, and float32 for the maps)."""
    offsets = np.arange(-half, half + 1e-9, PROFILE_STEP_PX)
    return offsets, offsets.astype(np.float32)


def _intersections(middles: np.ndarray, directions: np.ndarray) -> np.ndarray:
    """Corner i where edge i - 1 (side i-1 to i) meets edge i (side i to i+1): (4, 2)."""
    p, d = middles[PREVIOUS], directions[PREVIOUS]
    q, e = middles, directions
    # p + t d = q + s e: Cramer's rule on [d, -e] (t, s) = q - p
    r = q - p
    t = (r[:, 0] * e[:, 1] - r[:, 1] * e[:, 0]) / (d[:, 0] * e[:, 1] - d[:, 1] * e[:, 0])
    return p + t[:, None] * d


def region_around(corners: np.ndarray, grow_px: float, width: int, height: int) -> tuple[int, int, int, int]:
    """The box (x0, y0, x1, y1), whole pixels inside the image, around points (k, 2) grown by grow_px."""
    low, high = corners.min(axis=0) - grow_px, corners.max(axis=0) + grow_px
    x0, y0 = max(int(np.floor(low[0])), 0), max(int(np.floor(low[1])), 0)
    x1, y1 = min(int(np.ceil(high[0])), width), min(int(np.ceil(high[1])), height)
    return x0, y0, x1, y1
