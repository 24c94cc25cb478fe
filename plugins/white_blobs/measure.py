"""Finding bright blobs in a grey image and measuring their sub-pixel centroids.

Coordinates follow uvs_core.records: u right, v down, origin at the top-left corner of the
top-left pixel, so pixel (row i, col j) is centred at (j + 0.5, i + 0.5).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from .centroid import Blob, BlobStatus, measure_blobs
from .config import WhiteBlobsConfig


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
    blobs = measure_blobs(grey, [(components, k) for k in area_gated(components, config)], config, background)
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
    def of_seeded_region(cls, mask: np.ndarray, origin: tuple[int, int],
                         seeds: list[tuple[int, int]]) -> "ComponentLabels | None":
        """Components of a region's mask (top-left pixel at `origin`), component k the one holding
        seeds[k] (x, y, image pixels), when each seed is in a component of its own and nothing
        else is foreground; else None. One flood fill per seed labels and measures its component:
        a dot costs about its own area, where labelling the region costs its every pixel.
        `mask` becomes the labels (uint8)."""
        height, width = mask.shape
        foreground = cv2.countNonZero(mask)
        stats = []
        for x, y in seeds:
            x, y = x - origin[0], y - origin[1]
            if not (0 <= x < width and 0 <= y < height) or mask[y, x] != 255:
                return None  # the dot is not where it is expected, or shares another seed's component
            area, _, _, (bx, by, bw, bh) = cv2.floodFill(mask, None, (x, y), len(stats) + 1, flags=8)
            stats.append((bx + origin[0], by + origin[1], bw, bh, area))
            foreground -= area
        if foreground:
            return None  # other components: only labelling the region finds them all
        return cls(mask, np.array(stats, np.int32).reshape(-1, 5), origin)

    def first_pixel(self, k: int) -> tuple[int, int]:
        """(y, x) of component k's first pixel in raster order, image pixels."""
        x, y, w = self.stats[k, :3].tolist()
        ox, oy = self.origin
        return y, x + int(np.argmax(self.labels[y - oy, x - ox:x - ox + w] == k + 1))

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
