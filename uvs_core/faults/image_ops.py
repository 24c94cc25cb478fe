"""Image operations of the camera faults, on float32 working images (H, W) or (H, W, 3) in grey
levels; `to_uint8` turns the result back into a camera image.

Coordinates follow uvs_core.records: (u, v) px, v down, pixel (row i, col j) centred at
(j + 0.5, i + 0.5).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

SUPERSAMPLE = 4  # samples per pixel side when filling a disc: smooth sub-pixel motion
MIN_DOT_AREA_PX = 3
EDGE_MARGIN_PX = 1.5  # anti-aliased edge pixels below the threshold still show a dot
HALF_PIXEL_DIAGONAL = 0.5 * np.sqrt(2.0)


def to_float(image: np.ndarray) -> np.ndarray:
    return image.astype(np.float32)


def to_uint8(image: np.ndarray) -> np.ndarray:
    return np.rint(np.clip(image, 0, 255)).astype(np.uint8)


def add_gaussian_noise(image: np.ndarray, sigma: float, rng: np.random.Generator) -> np.ndarray:
    return image + sigma * rng.standard_normal(image.shape, dtype=np.float32)


def gain_offset(image: np.ndarray, gain: float, offset: float) -> np.ndarray:
    return image * np.float32(gain) + np.float32(offset)


def gaussian_blur(image: np.ndarray, sigma_px: float) -> np.ndarray:
    return cv2.GaussianBlur(image, (0, 0), sigmaX=sigma_px, sigmaY=sigma_px, borderType=cv2.BORDER_REFLECT)


def fill_disc(image: np.ndarray, centre: np.ndarray, radius: float, grey: float) -> None:
    """Paint a disc of grey level `grey` in place, edge pixels blended by their coverage."""
    u, v = centre
    rows, cols = _span(v, radius, image.shape[0]), _span(u, radius, image.shape[1])
    if rows.size == 0 or cols.size == 0:
        return
    offsets = (np.arange(SUPERSAMPLE) + 0.5) / SUPERSAMPLE
    ys = (rows[:, None] + offsets).ravel() - v
    xs = (cols[:, None] + offsets).ravel() - u
    inside = ys[:, None] ** 2 + xs[None, :] ** 2 <= radius ** 2
    coverage = inside.reshape(rows.size, SUPERSAMPLE, cols.size, SUPERSAMPLE).mean(axis=(1, 3))
    _blend(image, rows, cols, coverage.astype(np.float32), grey)


def fill_rectangle(image: np.ndarray, centre: np.ndarray, size: tuple[float, float], grey: float) -> None:
    """Paint an axis-aligned rectangle (width, height) px in place, edge pixels blended by their
    exact coverage."""
    (u, v), (width, height) = centre, size
    rows, cols = _span(v, height / 2, image.shape[0]), _span(u, width / 2, image.shape[1])
    if rows.size == 0 or cols.size == 0:
        return
    cover_v = _interval_coverage(rows, v - height / 2, v + height / 2)
    cover_u = _interval_coverage(cols, u - width / 2, u + width / 2)
    _blend(image, rows, cols, np.outer(cover_v, cover_u).astype(np.float32), grey)


def _span(centre: float, half: float, size: int) -> np.ndarray:
    """Pixel indices along one axis that an extent centre +- half touches, clipped to the image."""
    return np.arange(max(int(np.floor(centre - half)), 0), min(int(np.ceil(centre + half)), size))


def _interval_coverage(pixels: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """The part of each pixel [p, p + 1) inside [lo, hi]: in (0, 1] for the pixels _span gives."""
    return np.minimum(pixels + 1.0, hi) - np.maximum(pixels, lo)


def _blend(image: np.ndarray, rows: np.ndarray, cols: np.ndarray, coverage: np.ndarray, grey: float) -> None:
    window = image[rows[0]:rows[-1] + 1, cols[0]:cols[-1] + 1]
    if window.ndim == 3:
        coverage = coverage[:, :, None]
    window += coverage * (np.float32(grey) - window)


@dataclass(frozen=True)
class BrightDot:
    """A bright connected component: centre (u, v) px and the radius, px, of a disc that holds it
    whole (with its anti-aliased edge)."""

    centre: np.ndarray
    radius: float


def find_bright_dots(image: np.ndarray) -> list[BrightDot]:
    """The bright blobs of a camera image (uint8), by Otsu's threshold and connected components,
    leaving out those that touch the image border (a robot link, a clipped object) and specks."""
    grey = image if image.ndim == 2 else cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
    _, mask = cv2.threshold(grey, 0, 255, cv2.THRESH_BINARY + cv2.THRESH_OTSU)
    count, labels, stats, centroids = cv2.connectedComponentsWithStats(mask, connectivity=8)
    height, width = grey.shape
    dots = []
    for label in range(1, count):
        x, y, w, h, area = stats[label]
        if area < MIN_DOT_AREA_PX or x == 0 or y == 0 or x + w == width or y + h == height:
            continue
        centre = centroids[label] + 0.5  # pixel-centre convention
        rows, cols = np.nonzero(labels[y:y + h, x:x + w] == label)
        reach = np.hypot(cols + x + 0.5 - centre[0], rows + y + 0.5 - centre[1]).max()
        dots.append(BrightDot(centre, float(reach) + HALF_PIXEL_DIAGONAL + EDGE_MARGIN_PX))
    return dots
