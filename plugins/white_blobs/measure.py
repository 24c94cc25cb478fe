"""Finding bright blobs in a grey image and measuring their sub-pixel centroids.

Coordinates follow uvs_core.records: u right, v down, origin at the top-left corner of the
top-left pixel, so pixel (row i, col j) is centred at (j + 0.5, i + 0.5).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from typing import Literal

import cv2
import numpy as np

from .config import WhiteBlobsConfig

BlobStatus = Literal["ok", "border", "shape"]

# Fewer background pixels than this in a window's outer ring and the local background estimate
# is too noisy; the image's median grey level is used instead.
MIN_RING_PIXELS = 8

_DILATE_KERNEL = np.ones((3, 3), np.uint8)


@dataclass(frozen=True)
class Blob:
    """One connected bright component that passed the area gate.

    u, v : intensity-weighted centroid, px (pixel-centre convention)
    area_px : foreground (above-threshold) pixel count
    mass : sum of background-subtracted intensity over the blob's window, grey levels x px;
        proportional to the area for equally bright dots, and smooth under sub-pixel motion
    fill_ratio : area_px / bounding-box area (pi/4 for a disc)
    aspect : sqrt(largest / smallest principal second moment) of the foreground (1 for a disc)
    background : grey level subtracted before weighting
    bbox : (x, y, w, h) of the foreground, px indices
    status : "ok" (a usable dot), "border" (clipped by the image edge: centroid biased) or
        "shape" (failed the fill-ratio / aspect gates)
    note : why the status is not "ok"
    """

    u: float
    v: float
    area_px: int
    mass: float
    fill_ratio: float
    aspect: float
    background: float
    bbox: tuple[int, int, int, int]
    status: BlobStatus
    note: str = ""

    @cached_property
    def position(self) -> np.ndarray:
        """(u, v), shape (2,); one array per blob (tracking asks for it often), not to be modified."""
        return np.array([self.u, self.v])

    def where(self) -> str:
        return where([self.position])


def where(points) -> str:
    """Points (u, v) as '(u, v), ...' with one decimal, for messages."""
    return ", ".join(f"({u:.1f}, {v:.1f})" for u, v in points)


@dataclass(frozen=True)
class Detection:
    """All blobs of one frame with the levels used to find them.

    blobs : blobs that passed the area gate, in component order
    threshold : grey level used (pixels above it are foreground)
    background : median grey level of the whole image
    """

    blobs: list[Blob]
    threshold: int
    background: float

    def with_status(self, status: BlobStatus) -> list[Blob]:
        return [blob for blob in self.blobs if blob.status == status]


def as_grey_uint8(image) -> np.ndarray:
    """Validate a camera image and return it as a contiguous grey uint8 array (H, W).

    Accepts uint8 grey (H, W), (H, W, 1) or BGR (H, W, 3), and float grey/BGR with values in [0, 1].
    Raises ValueError naming the problem for anything else: this is a caller's bug, not a bad scene.
    """
    if not isinstance(image, np.ndarray):
        raise ValueError(f"white_blobs: image must be a numpy array, got {type(image).__name__}")
    if image.size == 0:
        raise ValueError(f"white_blobs: image is empty (shape {image.shape})")
    if not (image.ndim == 2 or (image.ndim == 3 and image.shape[2] in (1, 3))):
        raise ValueError(f"white_blobs: image must be grey (H, W) or BGR (H, W, 3), got shape {image.shape}")
    if image.dtype != np.uint8:
        image = _float_image_as_uint8(image)
    if image.ndim == 3:
        image = image[:, :, 0] if image.shape[2] == 1 else cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
    return np.ascontiguousarray(image)


def _float_image_as_uint8(image: np.ndarray) -> np.ndarray:
    if image.dtype not in (np.float32, np.float64):
        raise ValueError(f"white_blobs: image dtype must be uint8 (or float32/float64 in [0, 1]), "
                         f"got {image.dtype}")
    if not np.all(np.isfinite(image)):
        raise ValueError(f"white_blobs: float image contains {np.count_nonzero(~np.isfinite(image))} "
                         "non-finite values (NaN or inf)")
    low, high = float(image.min()), float(image.max())
    if low < 0.0 or high > 1.0:
        raise ValueError(f"white_blobs: float image values must lie in [0, 1], got [{low:g}, {high:g}]")
    return np.rint(image * 255.0).astype(np.uint8)


def grey_histogram(grey: np.ndarray) -> np.ndarray:
    """Pixel count per grey level, shape (256,)."""
    return cv2.calcHist([grey], [0], None, [256], [0, 256]).ravel()


def histogram_median(histogram: np.ndarray) -> float:
    """Median grey level from the histogram (much faster than np.median on a full frame)."""
    return float(np.searchsorted(np.cumsum(histogram), histogram.sum() / 2.0))


def otsu_threshold(histogram: np.ndarray) -> int:
    """Otsu's threshold t (foreground > t) from the histogram, as cv2.THRESH_OTSU but without a
    second pass over the image."""
    levels = np.arange(256, dtype=float)
    below = np.cumsum(histogram)
    above = below[-1] - below
    first_moment = np.cumsum(histogram * levels)
    with np.errstate(divide="ignore", invalid="ignore"):
        mean_below = first_moment / below
        mean_above = (first_moment[-1] - first_moment) / above
        between = below * above * (mean_below - mean_above) ** 2
    return int(np.argmax(np.nan_to_num(between)))


def choose_threshold(histogram: np.ndarray, config: WhiteBlobsConfig, background: float) -> int:
    if config.threshold != "otsu":
        return config.threshold
    # Otsu always splits the histogram in two, even when there is nothing but noise.
    return int(max(otsu_threshold(histogram), min(background + config.min_contrast, 254)))


def detect_blobs(grey: np.ndarray, config: WhiteBlobsConfig) -> Detection:
    """Threshold, label the connected components, gate them by area and measure each survivor."""
    histogram = grey_histogram(grey)
    background = histogram_median(histogram)
    threshold = choose_threshold(histogram, config, background)
    _, mask = cv2.threshold(grey, threshold, 255, cv2.THRESH_BINARY)
    components = ComponentLabels.of(mask)
    blobs = [measure_blob(grey, components, k, config, background) for k in area_gated(components, config)]
    return Detection(blobs, threshold, background)


def area_gated(components: ComponentLabels, config: WhiteBlobsConfig) -> list[int]:
    areas = components.stats[:, cv2.CC_STAT_AREA]
    return [int(k) for k in np.flatnonzero((areas >= config.min_area_px) & (areas <= config.max_area_px))]


def true_runs(flags: np.ndarray) -> np.ndarray:
    """[start, stop) index pairs of the runs of True in a 1-D bool array: shape (R, 2)."""
    edges = np.flatnonzero(np.diff(np.concatenate([[False], flags, [False]]).astype(np.int8)))
    return edges.reshape(-1, 2)


def foreground_boxes(mask: np.ndarray) -> list[tuple[int, int, int, int]]:
    """Boxes (x0, y0, x1, y1) covering all foreground, separated by empty rows or columns.

    Cuts the image into bands of non-empty rows, then each band into runs of non-empty columns.
    No 8-connected component can cross an empty row or column, so labelling each box on its
    own gives the same components as labelling the full frame, at a fraction of the cost for a
    few small dots (connected components over a whole 640x480 frame take ~1 ms).
    """
    # REDUCE_SUM into int32 is vectorised; REDUCE_MAX on uint8 is ~40x slower.
    rows = cv2.reduce(mask, 1, cv2.REDUCE_SUM, dtype=cv2.CV_32S).ravel() > 0
    boxes = []
    for y0, y1 in true_runs(rows):
        columns = cv2.reduce(mask[y0:y1], 0, cv2.REDUCE_SUM, dtype=cv2.CV_32S).ravel() > 0
        boxes += [(int(x0), int(y0), int(x1), int(y1)) for x0, x1 in true_runs(columns)]
    return boxes


@dataclass(frozen=True)
class ComponentLabels:
    """8-connected components of a foreground mask, over the whole image or one region of it.

    labels : ndarray, shape (h, w), int32: 0 = background, k + 1 = component k
    stats : ndarray, shape (K, 5), (x, y, w, h, area) of component k in image coordinates
    origin : (x, y) of labels[0, 0] in the image
    """

    labels: np.ndarray
    stats: np.ndarray
    origin: tuple[int, int] = (0, 0)

    @classmethod
    def of(cls, mask: np.ndarray) -> "ComponentLabels":
        labels = np.zeros(mask.shape, np.int32)
        all_stats = [np.zeros((0, 5), np.int32)]
        for x0, y0, x1, y1 in foreground_boxes(mask):
            n, box_labels, stats, _ = cv2.connectedComponentsWithStats(
                np.ascontiguousarray(mask[y0:y1, x0:x1]), connectivity=8, ltype=cv2.CV_32S)
            first = sum(len(s) for s in all_stats)  # components so far, so labels stay unique
            labels[y0:y1, x0:x1] = np.where(box_labels > 0, box_labels + first, 0)
            stats = stats[1:, :5].copy()  # row 0 is the box's background
            stats[:, cv2.CC_STAT_LEFT] += x0
            stats[:, cv2.CC_STAT_TOP] += y0
            all_stats.append(stats)
        return cls(labels, np.concatenate(all_stats))

    @classmethod
    def of_region(cls, mask: np.ndarray, origin: tuple[int, int]) -> "ComponentLabels":
        """Components of a region's mask whose top-left pixel is at `origin` in the image."""
        # connectedComponentsWithStats costs ~5x connectedComponents on a small region; a
        # tracking window holds one or two components, whose stats are cheap to take one by one.
        n, labels = cv2.connectedComponents(mask, connectivity=8, ltype=cv2.CV_32S)
        stats = np.zeros((n - 1, 5), np.int32)
        for k in range(1, n):
            own = mask if n == 2 else (labels == k).view(np.uint8)
            x, y, w, h = cv2.boundingRect(own)
            stats[k - 1] = (x + origin[0], y + origin[1], w, h, cv2.countNonZero(own))
        return cls(labels, stats, origin)


def measuring_window(stats_row, margin: int, width: int, height: int) -> tuple[int, int, int, int]:
    """(x0, y0, x1, y1): a component's bounding box grown by `margin`, clipped to the image."""
    x, y, w, h = stats_row[:4]
    return max(x - margin, 0), max(y - margin, 0), min(x + w + margin, width), min(y + h + margin, height)


def measure_blob(grey: np.ndarray, components: ComponentLabels, k: int, config: WhiteBlobsConfig,
                 image_background: float) -> Blob:
    """Measure component k: shape gates, border test and intensity-weighted centroid.

    The same computation whether `components` covers the whole image or a tracking window.
    """
    stats = components.stats[k].tolist()
    x, y, w, h, area = stats
    height, width = grey.shape
    x0, y0, x1, y1 = measuring_window(stats, config.window_margin_px, width, height)
    window = grey[y0:y1, x0:x1].astype(np.float32)
    ox, oy = components.origin  # the window lies inside the labelled region (the caller checks)
    window_labels = components.labels[y0 - oy:y1 - oy, x0 - ox:x1 - ox]
    own = np.equal(window_labels, k + 1).view(np.uint8)  # 0/1, no copy
    aspect = elongation(own)
    fill_ratio = area / float(w * h)
    # Dilating by margin - 1 takes in the anti-aliased edge pixels below the threshold and
    # leaves at least a one-pixel ring of pure background at the window's edge.
    support = cv2.dilate(own, _DILATE_KERNEL, iterations=config.window_margin_px - 1).view(bool)
    unclaimed = window_labels == 0
    ring = unclaimed > support  # unclaimed and not support
    background = ring_median(window, ring) if np.count_nonzero(ring) >= MIN_RING_PIXELS else image_background
    weights = window - np.float32(background)
    weights[~(support & (unclaimed | own.view(bool)))] = 0.0  # other blobs' pixels and the ring
    np.maximum(weights, 0.0, out=weights)
    u, v, mass = weighted_centroid(weights, x0, y0)

    status, note = classify(x, y, w, h, width, height, fill_ratio, aspect, config)
    return Blob(u, v, area, mass, fill_ratio, aspect, background, (x, y, w, h), status, note)


def ring_median(window: np.ndarray, ring: np.ndarray) -> float:
    """Median of the window's background ring (np.partition: np.median's overhead is 4x larger here)."""
    values = window[ring]
    middle = len(values) // 2
    ordered = np.partition(values, [middle - 1, middle])
    return float(ordered[middle] if len(values) % 2 else 0.5 * (ordered[middle - 1] + ordered[middle]))


def weighted_centroid(weights: np.ndarray, x0: int, y0: int) -> tuple[float, float, float]:
    """Centroid (u, v) in image px of a window whose top-left pixel is (x0, y0), and its mass.

    weights : ndarray, shape (h, w), float32, non-negative (cv2.moments sums them in double)
    """
    moments = cv2.moments(weights)
    mass = moments["m00"]
    if mass <= 0.0:  # cannot happen for a component above threshold, but never divide by zero
        return float("nan"), float("nan"), 0.0
    return x0 + 0.5 + moments["m10"] / mass, y0 + 0.5 + moments["m01"] / mass, mass


def elongation(own: np.ndarray) -> float:
    """sqrt(largest / smallest principal second moment) of a binary mask (uint8, 0/1)."""
    moments = cv2.moments(own)  # the mask is 0/1 already (and binaryImage=True is 2x slower)
    m00 = moments["m00"]
    # + 1/12: a pixel is a unit square, not a point, so a one-pixel-wide line is not infinitely thin.
    a = moments["mu20"] / m00 + 1.0 / 12.0
    c = moments["mu02"] / m00 + 1.0 / 12.0
    b = moments["mu11"] / m00
    spread = math.hypot(a - c, 2.0 * b) / 2.0
    largest, smallest = (a + c) / 2.0 + spread, (a + c) / 2.0 - spread
    return math.sqrt(largest / smallest)


def classify(x: int, y: int, w: int, h: int, width: int, height: int, fill_ratio: float, aspect: float,
             config: WhiteBlobsConfig) -> tuple[BlobStatus, str]:
    m = config.border_margin_px
    if x < m or y < m or x + w > width - m or y + h > height - m:
        return "border", f"within {m} px of the image border"
    if fill_ratio < config.min_fill_ratio:
        return "shape", f"fill ratio {fill_ratio:.2f} < min_fill_ratio {config.min_fill_ratio:g}"
    if aspect > config.max_aspect:
        return "shape", f"aspect {aspect:.2f} > max_aspect {config.max_aspect:g}"
    return "ok", ""
