"""Connected components of a foreground mask, labelled box by box (see foreground_boxes) or in
one region, as the blob finder and the tracking windows need them."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np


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
