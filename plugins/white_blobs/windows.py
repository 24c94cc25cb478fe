"""Detection in tracking windows: the dots measured only around where tracking expects them.

A window is a region of the image (x0, y0, x1, y1), pixel indices, x1 and y1 exclusive. Inside it
the frame is thresholded at the level the last full-frame search chose, its components labelled
and each measured by the same `measure_blobs` as the full-frame path, so a dot whose component and
measuring window lie inside its tracking window gets the very centroid the full search would give
it at that threshold. Anything that could differ from the full search (a component cut by a
window's edge, a measuring window leaving the region) makes the windows refuse the frame, and
the extractor searches the full frame instead.

The windows are labelled by flood fills from the pixels where the dots are expected, over the
windows' bounding box when the dots are all that is bright there (the usual case: dots on a dark
board), else window by window when they are all that is bright in it, else by labelling the
window's every pixel: each way the same components, the fills at a fraction of the cost.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from .centroid import measure_blobs
from .components import ComponentLabels
from .config import WhiteBlobsConfig
from .measure import Detection

Window = tuple[int, int, int, int]
Seed = tuple[int, int]  # a pixel (x, y) where a dot is expected
Region = tuple[Window, list[Seed]]  # a window and the seeds of the dots it is to hold


def window_around(position: tuple[float, float], half_size: float, width: int, height: int) -> Window:
    """The square window of half side `half_size` px centred on `position` (u, v), clipped to the image."""
    u, v = position
    x0, y0 = max(math.floor(u - half_size), 0), max(math.floor(v - half_size), 0)
    x1, y1 = min(math.ceil(u + half_size), width), min(math.ceil(v + half_size), height)
    return x0, y0, x1, y1


def seed_pixel(position: tuple[float, float]) -> Seed:
    """The pixel (x, y) that holds the point `position` (u, v)."""
    u, v = position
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
    for window, components, members in label_regions(grey, merge_overlapping(regions), threshold):
        stats = components.stats.tolist()
        for k in members:
            is_gated = smallest <= stats[k][4] <= largest
            if cut_by_window(stats[k], window, margin if is_gated else 0, width, height):
                return None
            if is_gated:
                gated.append((components, k))
    return Detection(measure_blobs(grey, gated, config, background), threshold, background)


# The windows are labelled together, over their bounding box, while it is at most this many times
# their area: thresholding and counting a region costs little per pixel next to the call itself.
UNION_AREA_RATIO = 4


def label_regions(grey: np.ndarray, regions: list[Region],
                  threshold: int) -> list[tuple[Window, ComponentLabels, list[int]]]:
    """For each region (not overlapping another): its window, a labelling of the pixels above
    `threshold` holding all the window's components, and their indices in that labelling, in
    raster order of their first pixels (within a window, as labelling it would number them)."""
    (x0, y0, x1, y1), _ = regions[0]
    area = 0
    for (a0, b0, a1, b1), _ in regions:
        x0, y0, x1, y1 = min(x0, a0), min(y0, b0), max(x1, a1), max(y1, b1)
        area += (a1 - a0) * (b1 - b0)
    if (x1 - x0) * (y1 - y0) <= UNION_AREA_RATIO * area:
        # Usually the box holds nothing bright but the dots: one fill each labels them all.
        _, mask = cv2.threshold(grey[y0:y1, x0:x1], threshold, 255, cv2.THRESH_BINARY)
        components = ComponentLabels.of_seeded_region(mask, (x0, y0), [seed for _, seeds in regions for seed in seeds])
        if components is not None:
            labelled, first = [], 0
            for window, seeds in regions:
                labelled.append((window, components, in_raster_order(components, range(first, first + len(seeds)))))
                first += len(seeds)
            return labelled
    return [(window, *label_window(grey, window, seeds, threshold)) for window, seeds in regions]


def label_window(grey: np.ndarray, window: Window, seeds: list[Seed],
                 threshold: int) -> tuple[ComponentLabels, list[int]]:
    """The 8-connected components of the window's pixels above `threshold`, and their order."""
    x0, y0, x1, y1 = window
    region = grey[y0:y1, x0:x1]
    _, mask = cv2.threshold(region, threshold, 255, cv2.THRESH_BINARY)
    components = ComponentLabels.of_seeded_region(mask, (x0, y0), seeds)
    if components is not None:
        return components, in_raster_order(components, range(len(seeds)))
    _, mask = cv2.threshold(region, threshold, 255, cv2.THRESH_BINARY)  # the fills changed the mask
    components = ComponentLabels.of_region(mask, (x0, y0))
    return components, list(range(len(components.stats)))


def in_raster_order(components: ComponentLabels, members: range) -> list[int]:
    return list(members) if len(members) < 2 else sorted(members, key=components.first_pixel)


def cut_by_window(stats_row: list[int], window: Window, margin: int, width: int, height: int) -> bool:
    """Whether a component (x, y, w, h, area), grown by `margin` (or touching it, for margin 0),
    reaches an edge of the window that is not an edge of the image: there, the full frame would
    see more of it, or of its surroundings, than the window does."""
    x0, y0, x1, y1 = window
    x, y, w, h = stats_row[:4]
    reach = max(margin, 1)
    return ((x - reach < x0 and x0 > 0) or (y - reach < y0 and y0 > 0)
            or (x + w + reach > x1 and x1 < width) or (y + h + reach > y1 and y1 < height))
