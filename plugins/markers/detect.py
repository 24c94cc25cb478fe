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
def detector(name: str) -> cv2.aruco.ArucoDetector:
    """The detector of dictionary `name`, without its own corner refinement (refine() does it)."""
    params = cv2.aruco.DetectorParameters()
    params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_NONE
    return cv2.aruco.ArucoDetector(dictionary(name), params)


def detect(grey: np.ndarray, name: str, origin: tuple[int, int] = (0, 0)) -> list[Sighting]:
    """Every marker of dictionary `name` decoded in `grey` (a region of a frame whose top-left
    pixel is the frame's pixel `origin` = (x0, y0)), corners in the frame's px."""
    corners, ids, _ = detector(name).detectMarkers(grey)
    if ids is None:
        return []
    shift = np.array([origin[0] + 0.5, origin[1] + 0.5])
    return [Sighting(int(i), np.asarray(c, float).reshape(4, 2) + shift) for c, i in zip(corners, ids.ravel(), strict=True)]


def half_window_px(corners: np.ndarray, name: str, window_cells: float) -> int:
    """How far across each side the refinement looks, px, for a marker imaged with these corners
    (4, 2): a fraction of its cell as imaged (the mean side over the cell count), so the profiles
    see the black border cell inside and the white margin outside, never the next cell's edge."""
    sides = np.linalg.norm(corners - np.roll(corners, -1, axis=0), axis=1)
    cell = float(sides.mean()) / marker_cells(name)
    return int(np.clip(round(cell * window_cells), MIN_HALF_WINDOW_PX, MAX_HALF_WINDOW_PX))


def refine(grey: np.ndarray, corners: np.ndarray, half: int, passes: int = 2) -> np.ndarray:
    """The corners (4, 2) px as the intersections of the marker's 4 outer edges, each a straight
    line (perspective keeps it one) fitted to sub-pixel edge points along the side.

    A corner point itself is a poor measurement: anti-aliasing rounds it, and methods that look
    at it (cv2.cornerSubPix) are pulled ~0.15 px inward. The edges hold far more pixels, each
    telling the edge's position across it exactly: along a profile across a box-filtered straight
    step from black b to white w, the edge lies where the area above b, (w - b) times the
    distance to the profile's white end, has been reached.
    """
    image = grey.astype(np.float32)
    for _ in range(passes):
        lines = [_edge_line(image, corners[i], corners[(i + 1) % 4], corners.mean(axis=0), half) for i in range(4)]
        corners = np.array([_intersect(lines[(i - 1) % 4], lines[i]) for i in range(4)])
    return corners


PROFILE_STEP_PX = 0.25
ALONG = np.linspace(0.12, 0.88, 24)  # where along a side its profiles are taken (clear of the corners)


def _edge_line(image: np.ndarray, a: np.ndarray, b: np.ndarray, centre: np.ndarray, half: int):
    """(point, direction) of the straight edge near the side a-b: edge points from profiles across it."""
    along = (b - a) / np.linalg.norm(b - a)
    normal = np.array([along[1], -along[0]])
    if np.dot(normal, (a + b) / 2 - centre) < 0:
        normal = -normal  # outward: from the black border to the white margin
    offsets = np.arange(-half, half + 1e-9, PROFILE_STEP_PX)
    bases = a + np.outer(ALONG, b - a)
    points = bases[:, None, :] + offsets[None, :, None] * normal  # (profiles, samples, 2)
    maps = (points - 0.5).astype(np.float32)  # OpenCV samples pixel centres at whole numbers
    profiles = cv2.remap(image, maps[..., 0], maps[..., 1], cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    dark, bright = profiles[:, :2].mean(axis=1), profiles[:, -2:].mean(axis=1)
    contrast = bright - dark
    usable = contrast > 10.0  # a profile across no edge (covered, cut) tells nothing
    if usable.sum() < 4:
        return (a + b) / 2, along
    level = np.clip((profiles[usable] - dark[usable, None]) / contrast[usable, None], 0.0, 1.0)
    # trapezoid area of the rise, measured from the white end: the edge's distance from it
    area = PROFILE_STEP_PX * (level[:, 1:] + level[:, :-1]).sum(axis=1) / 2
    edge = bases[usable] + (offsets[-1] - area)[:, None] * normal
    middle = edge.mean(axis=0)
    _, _, vt = np.linalg.svd(edge - middle)  # total least squares: the line's direction
    return middle, vt[0]


def _intersect(line1, line2) -> np.ndarray:
    (p, d), (q, e) = line1, line2
    t = np.linalg.solve(np.column_stack([d, -e]), q - p)
    return p + t[0] * d


def region_around(corners: np.ndarray, grow_px: float, width: int, height: int) -> tuple[int, int, int, int]:
    """The box (x0, y0, x1, y1), whole pixels inside the image, around points (k, 2) grown by grow_px."""
    low, high = corners.min(axis=0) - grow_px, corners.max(axis=0) + grow_px
    x0, y0 = max(int(np.floor(low[0])), 0), max(int(np.floor(low[1])), 0)
    x1, y1 = min(int(np.ceil(high[0])), width), min(int(np.ceil(high[1])), height)
    return x0, y0, x1, y1
