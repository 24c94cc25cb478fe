"""Synthetic target images with known sub-pixel dot centres, for the feature-extractor tests.

Coordinates follow uvs_core.records: (u, v) px, v down, pixel (row i, col j) centred at
(j + 0.5, i + 0.5).
"""

from __future__ import annotations

import numpy as np

from uvs_core.records import Frame

BACKGROUND = 25.0  # the simulator's board is grey 0.1
FOREGROUND = 255.0
SMALL_RADIUS = 5.0
LARGE_RADIUS = 7.5  # dot 1: 1.5x the radius of the others, as in the simulator

# The four dots in the label convention of white_blobs: dot 1 top-left, then counter-clockwise
# as seen on screen (v down): bottom-left, bottom-right, top-right. Offsets in units of the
# half side of the square.
SQUARE = np.array([[-1.0, -1.0], [-1.0, 1.0], [1.0, 1.0], [1.0, -1.0]])


def disc_coverage(u: float, v: float, radius: float, rows: np.ndarray, cols: np.ndarray,
                  supersample: int) -> np.ndarray:
    """Fraction of each pixel (rows x cols) covered by the disc, from supersample^2 samples per pixel.

    supersample = 1 samples the pixel centre only: a hard-edged, aliased disc.
    rows, cols : ndarray, shape (h,), (w,) pixel indices
    Returns ndarray, shape (h, w), in [0, 1].
    """
    offsets = (np.arange(supersample) + 0.5) / supersample
    ys = (rows[:, None] + offsets[None, :]).ravel() - v
    xs = (cols[:, None] + offsets[None, :]).ravel() - u
    inside = (ys[:, None] ** 2 + xs[None, :] ** 2) <= radius ** 2
    h, w = len(rows), len(cols)
    return inside.reshape(h, supersample, w, supersample).mean(axis=(1, 3))


def render_discs(shape: tuple[int, int], centres, radii, supersample: int = 16, noise_std: float = 0.0,
                 rng: np.random.Generator | None = None, background: float = BACKGROUND,
                 foreground: float = FOREGROUND) -> np.ndarray:
    """Grey uint8 image (H, W) of bright discs on a dark background, box-filter anti-aliased.

    centres : array-like, shape (K, 2), (u, v) px; radii : array-like, shape (K,), px.
    Discs may extend past the image edge (they are clipped).
    """
    height, width = shape
    image = np.full(shape, background, dtype=float)
    for (u, v), radius in zip(np.asarray(centres, float), np.asarray(radii, float), strict=True):
        r0, r1 = max(int(np.floor(v - radius)) - 1, 0), min(int(np.ceil(v + radius)) + 2, height)
        c0, c1 = max(int(np.floor(u - radius)) - 1, 0), min(int(np.ceil(u + radius)) + 2, width)
        if r0 >= r1 or c0 >= c1:
            continue
        coverage = disc_coverage(u, v, radius, np.arange(r0, r1), np.arange(c0, c1), supersample)
        image[r0:r1, c0:c1] += (foreground - background) * coverage
    if noise_std > 0:
        image += (rng or np.random.default_rng(0)).normal(0.0, noise_std, shape)
    return np.rint(np.clip(image, 0, 255)).astype(np.uint8)


def square_target(centre=(320.0, 240.0), half_side: float = 60.0, roll_deg: float = 0.0) -> np.ndarray:
    """Centres (4, 2) of the four dots, in label order, rolled by roll_deg about `centre`."""
    angle = np.radians(roll_deg)
    rotation = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
    return np.asarray(centre, float) + half_side * SQUARE @ rotation.T


def dot_radii(count: int = 4, large: float = LARGE_RADIUS, small: float = SMALL_RADIUS) -> np.ndarray:
    return np.array([large] + [small] * (count - 1))


def frame_of(image: np.ndarray, seq: int = 0) -> Frame:
    return Frame(image=image, timestamp=0.01 * seq, seq=seq)
