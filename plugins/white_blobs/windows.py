"""Detection in tracking windows: the dots measured only around where tracking expects them.

A window is a region of the image (x0, y0, x1, y1), pixel indices, x1 and y1 exclusive. Inside it
the frame is thresholded at the level the last full-frame search chose, its components labelled
and each measured by the same `measure_blobs` as the full-frame path, so a dot whose component and
measuring window lie inside its tracking window gets the very centroid the full search would give
it at that threshold. Anything that could differ from the full search (a component cut by a
window's edge, a measuring window leaving the region) makes the windows refuse the frame, and
the extractor searches the full frame instead.

Each window is labelled by flood fills from the pixels where its dots are expected, when they hold
all its foreground (the usual case: a dot and dark board), else by labelling the whole window:
either way the same components, the fills at a fraction of the cost.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from .centroid import measure_blobs
from .config import WhiteBlobsConfig
from .measure import ComponentLabels, Detection

Window = tuple[int, int, int, int]
Seed = tuple[int, int]  # a pixel (x, y) where a dot is expected
Region = tuple[Window, list[Seed]]  # a window and the seeds of the dots it is to hold


def window_around(position: np.ndarray, half_size: float, width: int, height: int) -> Window:
    """The square window of half side `half_size` px centred on `position` (u, v), clipped to the image."""
    u, v = position.tolist()
    x0, y0 = max(math.floor(u - half_size), 0), max(math.floor(v - half_size), 0)
    x1, y1 = min(math.ceil(u + half_size), width), min(math.ceil(v + half_size), height)
    return x0, y0, x1, y1


def seed_pixel(position: np.ndarray) -> Seed:
    """The pixel (x, y) that holds the point `position` (u, v)."""
    u, v = position.tolist()
    return math.floor(u), math.floor(v)


def merge_overlapping(regions: list[Region]) -> list[Region]:
    """Regions whose windows overlap are replaced by one over their bounding box, holding the seeds
    of both, until none overlap (a blob is then labelled in exactly one region)."""
    merged = list(regions)
    changed = True
    while changed:
        changed = False
        for i in range(len(merged)):
            for j in range(i + 1, len(merged)):
                (a, seeds_a), (b, seeds_b) = merged[i], merged[j]
                if a[0] < b[2] and b[0] < a[2] and a[1] < b[3] and b[1] < a[3]:
                    window = (min(a[0], b[0]), min(a[1], b[1]), max(a[2], b[2]), max(a[3], b[3]))
                    merged[i] = (window, seeds_a + seeds_b)
                    del merged[j]
                    changed = True
                    break
            if changed:
                break
    return merged


def detect_in_windows(grey: np.ndarray, regions: list[Region], threshold: int, background: float,
                      config: WhiteBlobsConfig) -> Detection | None:
    """The blobs inside the regions' windows, or None when a window cannot stand in for the full frame."""
    height, width = grey.shape
    margin, smallest, largest = config.window_margin_px, config.min_area_px, config.max_area_px
    gated = []
    for window, seeds in merge_overlapping(regions):
        components = label_window(grey, window, seeds, threshold)
        for k, row in enumerate(components.stats.tolist()):
            is_gated = smallest <= row[4] <= largest
            if cut_by_window(row, window, margin if is_gated else 0, width, height):
                return None
            if is_gated:
                gated.append((components, k))
    return Detection(measure_blobs(grey, gated, config, background), threshold, background)


def label_window(grey: np.ndarray, window: Window, seeds: list[Seed], threshold: int) -> ComponentLabels:
    """The 8-connected components of the window's pixels above `threshold`."""
    x0, y0, x1, y1 = window
    region = grey[y0:y1, x0:x1]
    _, mask = cv2.threshold(region, threshold, 255, cv2.THRESH_BINARY)
    components = ComponentLabels.of_seeded_region(mask, (x0, y0), seeds)
    if components is None:  # the fills changed the mask
        _, mask = cv2.threshold(region, threshold, 255, cv2.THRESH_BINARY)
        components = ComponentLabels.of_region(mask, (x0, y0))
    return components


def cut_by_window(stats_row: list[int], window: Window, margin: int, width: int, height: int) -> bool:
    """Whether a component (x, y, w, h, area), grown by `margin` (or touching it, for margin 0),
    reaches an edge of the window that is not an edge of the image: there, the full frame would
    see more of it, or of its surroundings, than the window does."""
    x0, y0, x1, y1 = window
    x, y, w, h = stats_row[:4]
    reach = max(margin, 1)
    return ((x - reach < x0 and x0 > 0) or (y - reach < y0 and y0 > 0)
            or (x + w + reach > x1 and x1 < width) or (y + h + reach > y1 and y1 < height))
