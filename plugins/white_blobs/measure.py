"""Finding bright blobs in a grey image and measuring their sub-pixel centroids.

Coordinates follow uvs_core.records: u right, v down, origin at the top-left corner of the
top-left pixel, so pixel (row i, col j) is centred at (j + 0.5, i + 0.5).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from .centroid import Blob, BlobStatus, measure_blobs
from .components import ComponentLabels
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


def as_grey_uint8(image, who: str = "white_blobs") -> np.ndarray:
    """Validate a camera image and return it as a contiguous grey uint8 array (H, W).

    Accepts uint8 grey (H, W), (H, W, 1) or BGR (H, W, 3), and float grey/BGR with values in [0, 1].
    Raises ValueError naming the problem, after `who` (the extractor that was given the image), for
    anything else: this is a caller's bug, not a bad scene.
    """
    if not isinstance(image, np.ndarray):
        raise ValueError(f"{who}: image must be a numpy array, got {type(image).__name__}")
    if image.size == 0:
        raise ValueError(f"{who}: image is empty (shape {image.shape})")
    if not (image.ndim == 2 or (image.ndim == 3 and image.shape[2] in (1, 3))):
        raise ValueError(f"{who}: image must be grey (H, W) or BGR (H, W, 3), got shape {image.shape}")
    if image.dtype != np.uint8:
        image = _float_image_as_uint8(image, who)
    if image.ndim == 3:
        image = image[:, :, 0] if image.shape[2] == 1 else cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
    return np.ascontiguousarray(image)


def _float_image_as_uint8(image: np.ndarray, who: str) -> np.ndarray:
    if image.dtype not in (np.float32, np.float64):
        raise ValueError(f"{who}: image dtype must be uint8 (or float32/float64 in [0, 1]), "
                         f"got {image.dtype}")
    if not np.all(np.isfinite(image)):
        raise ValueError(f"{who}: float image contains {np.count_nonzero(~np.isfinite(image))} "
                         "non-finite values (NaN or inf)")
    low, high = float(image.min()), float(image.max())
    if low < 0.0 or high > 1.0:
        raise ValueError(f"{who}: float image values must lie in [0, 1], got [{low:g}, {high:g}]")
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
