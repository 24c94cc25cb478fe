"""Measuring blobs: shape gates, border test and the background-subtracted, intensity-weighted
centroid over a small window around each blob, several blobs per call (the per-call cost of
numpy, not the pixels, dominates for a few small dots).

Coordinates follow uvs_core.records: u right, v down, origin at the top-left corner of the
top-left pixel, so pixel (row i, col j) is centred at (j + 0.5, i + 0.5).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property, lru_cache
from typing import TYPE_CHECKING, Literal

import cv2
import numpy as np

from .config import WhiteBlobsConfig

if TYPE_CHECKING:
    from .components import ComponentLabels

BlobStatus = Literal["ok", "border", "shape"]

# Fewer background pixels than this in a window's outer ring and the local background estimate
# is too noisy; the image's median grey level is used instead.
MIN_RING_PIXELS = 8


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



def measuring_window(stats_row, margin: int, width: int, height: int) -> tuple[int, int, int, int]:
    """(x0, y0, x1, y1): a component's bounding box grown by `margin`, clipped to the image."""
    x, y, w, h = stats_row[:4]
    return max(x - margin, 0), max(y - margin, 0), min(x + w + margin, width), min(y + h + margin, height)


def measure_blobs(grey: np.ndarray, components: list[tuple["ComponentLabels", int]], config: WhiteBlobsConfig,
                  image_background: float) -> list[Blob]:
    """Measure each (labelling, k): component k of a labelling of the whole image or of a region.

    The same computation whether a labelling covers the whole image or a tracking window (each
    blob's measuring window must lie inside its labelled region; the caller checks). Blobs of
    similar window size are measured together, one numpy call per step for all of them.
    """
    height, width = grey.shape
    margin = config.window_margin_px
    rows = [labelling.stats[k].tolist() for labelling, k in components]
    boxes = [measuring_window(row, margin, width, height) for row in rows]
    groups = size_groups([(x1 - x0) * (y1 - y0) for x0, y0, x1, y1 in boxes])
    if len(groups) == 1:  # the usual case: the dots alone, in their order
        return measure_group(grey, components, rows, boxes, config, image_background)
    measured: dict[int, Blob] = {}
    for members in groups:
        group = measure_group(grey, [components[i] for i in members], [rows[i] for i in members],
                              [boxes[i] for i in members], config, image_background)
        measured.update(zip(members, group, strict=False))
    return [measured[i] for i in range(len(components))]


# Windows are measured in one batch while the largest is at most this many times the smallest
# in area: the dots of a target together, a lamp not padded out to with them.
GROUP_AREA_RATIO = 8


def size_groups(areas: list[int]) -> list[list[int]]:
    """Indices into `areas`, in groups of similar size (see GROUP_AREA_RATIO)."""
    groups: list[list[int]] = []
    for i in sorted(range(len(areas)), key=areas.__getitem__):
        if groups and areas[i] <= GROUP_AREA_RATIO * areas[groups[-1][0]]:
            groups[-1].append(i)
        else:
            groups.append([i])
    return groups


def measure_group(grey: np.ndarray, components: list[tuple["ComponentLabels", int]], rows: list[list[int]],
                  boxes: list[tuple[int, int, int, int]], config: WhiteBlobsConfig,
                  image_background: float) -> list[Blob]:
    """Measure blobs whose windows are stacked into one (K, h, w) array, each at the left of its
    slice below `pad` empty rows; padding pixels have label -1 and take part in nothing.

    The pixels are handled in whole-stack numpy calls, the few numbers per blob in plain Python
    (a numpy call on K values costs more than the arithmetic); both in float64, so in the same
    IEEE operations either way."""
    height, width = grey.shape
    pad = config.window_margin_px - 1  # the dilation's reach: it cannot cross into the next slice
    count = len(components)
    h = max(y1 - y0 for _, y0, _, y1 in boxes) + 2 * pad
    w = max(x1 - x0 for x0, _, x1, _ in boxes)
    pixels = np.zeros((count, h, w), np.uint8)
    labels = np.empty((count, h, w), np.int32)
    labels.fill(-1)
    for i, ((labelling, _), (x0, y0, x1, y1)) in enumerate(zip(components, boxes, strict=False)):
        ox, oy = labelling.origin
        pixels[i, pad:pad + y1 - y0, :x1 - x0] = grey[y0:y1, x0:x1]
        labels[i, pad:pad + y1 - y0, :x1 - x0] = labelling.labels[y0 - oy:y1 - oy, x0 - ox:x1 - ox]
    own = labels == np.array([k + 1 for _, k in components], np.int32)[:, None, None]
    # Dilating by margin - 1 takes in the anti-aliased edge pixels below the threshold and
    # leaves at least a one-pixel ring of pure background at the window's edge. (On the stack
    # turned on its side: OpenCV's filters cost per row.)
    # (pad passes of a 3x3 square are one pass of a (2 pad + 1) square.)
    support = cv2.dilate(np.ascontiguousarray(own.view(np.uint8).reshape(count * h, w).T),
                         square_kernel(2 * pad + 1)).T.reshape(count, h, w).view(bool)
    unclaimed = labels == 0
    ring = unclaimed > support  # unclaimed and not support
    backgrounds = ring_medians(pixels, ring, image_background)
    # One product for both: the weights' moments (mass and centroid) and the mask's (elongation).
    # The weights, grey level minus an integer or half-integer background, are exact in float64
    # as in float32.
    weights_and_mask = np.empty((2 * count, h, w))
    weights = weights_and_mask[:count]
    np.subtract(pixels, np.array(backgrounds)[:, None, None], out=weights)
    np.maximum(weights, 0.0, out=weights)
    weights *= support & (unclaimed | own)  # not other blobs' pixels, the ring or the padding
    weights_and_mask[count:] = own
    moments = (weights_and_mask.reshape(2 * count, h * w) @ moment_basis(h, w)).tolist()  # (BLAS: same dtypes)
    aspects = elongation(moments[count:])
    blobs = []
    for i, ((x, y, bw, bh, area), (x0, y0, _, _)) in enumerate(zip(rows, boxes, strict=False)):
        fill_ratio = area / float(bw * bh)
        status, note = classify(x, y, bw, bh, width, height, fill_ratio, aspects[i], config)
        mass, sum_x, sum_y = moments[i][:3]
        # A zero mass needs a fixed threshold below the image's median; such a blob's centroid is NaN.
        u, v = (x0 + 0.5 + sum_x / mass, y0 - pad + 0.5 + sum_y / mass) if mass > 0 else (float("nan"),) * 2
        blobs.append(Blob(u, v, area, mass, fill_ratio, aspects[i], backgrounds[i], (x, y, bw, bh), status, note))
    return blobs


def ring_medians(pixels: np.ndarray, ring: np.ndarray, image_background: float) -> list[float]:
    """Median grey level of each window's background ring, K values; the image's median where a
    ring has fewer than MIN_RING_PIXELS pixels (too noisy an estimate).

    pixels : (K, h, w) uint8; ring : (K, h, w) bool
    """
    count, h, w = pixels.shape
    if count == 0:
        return []
    # The ring pixels of all windows in one sort, each keyed by its window, then its grey level.
    keys = (window_keys(count, h, w) + pixels)[ring]
    keys.sort(kind="stable")  # (a radix sort for 16-bit keys)
    ends = np.searchsorted(keys, window_key_ends(count)).tolist()
    starts = [0] + ends[:-1]
    counts = [end - start for start, end in zip(starts, ends, strict=True)]
    # The two middle keys of each ring (the same one for an odd count).
    middles = [i for start, n in zip(starts, counts, strict=True) if n >= MIN_RING_PIXELS
               for i in (start + n // 2, start + (n - 1) // 2)]
    levels = iter((keys[middles] & 255).tolist())
    medians = []
    for n in counts:
        if n < MIN_RING_PIXELS:
            medians.append(image_background)
        else:
            upper, lower = next(levels), next(levels)
            medians.append(float(upper) if n % 2 == 1 else 0.5 * (lower + upper))
    return medians


@lru_cache(maxsize=64)
def window_keys(count: int, h: int, w: int) -> np.ndarray:
    """256 times its window's index for every pixel of a (count, h, w) stack: added to a grey
    level, a key that sorts by window first (16-bit for up to 256 windows)."""
    keys = np.repeat(np.arange(count, dtype=key_type(count)) * 256, h * w).reshape(count, h, w)
    keys.flags.writeable = False
    return keys


@lru_cache(maxsize=64)
def window_key_ends(count: int) -> np.ndarray:
    """The first key past each of `count` windows' keys (see window_keys)."""
    ends = np.arange(1, count + 1, dtype=np.uint32) * 256  # (65536, the end of window 256, needs 32 bits)
    ends.flags.writeable = False
    return ends


def key_type(count: int) -> type:
    return np.uint16 if count <= 256 else np.uint32


@lru_cache(maxsize=8)
def square_kernel(side: int) -> np.ndarray:
    kernel = np.ones((side, side), np.uint8)
    kernel.flags.writeable = False
    return kernel


@lru_cache(maxsize=64)
def moment_basis(h: int, w: int) -> np.ndarray:
    """Columns 1, x, y, x^2, y^2, xy over an (h, w) window flattened row by row, pixel (i, j) at
    (x, y) = (j, i): shape (h w, 6), float64 (a product with it sums in double)."""
    ys, xs = np.divmod(np.arange(h * w, dtype=np.float64), w)
    basis = np.stack([np.ones_like(xs), xs, ys, xs * xs, ys * ys, xs * ys], axis=1)
    basis.flags.writeable = False
    return basis


def elongation(moments: list[list[float]]) -> list[float]:
    """sqrt(largest / smallest principal second moment) of binary masks from their raw moments
    (m00, m10, m01, m20, m02, m11), one list per mask."""
    halves, differences, twice_b = [], [], []
    for m00, m10, m01, m20, m02, m11 in moments:
        mean_x, mean_y = m10 / m00, m01 / m00
        # + 1/12: a pixel is a unit square, not a point, so a one-pixel-wide line is not infinitely thin.
        a = m20 / m00 - mean_x * mean_x + 1.0 / 12.0
        c = m02 / m00 - mean_y * mean_y + 1.0 / 12.0
        b = m11 / m00 - mean_x * mean_y
        halves.append((a + c) / 2.0)
        differences.append(a - c)
        twice_b.append(2.0 * b)
    # numpy's hypot, not math.hypot: they differ in the last bit now and then.
    spreads = (np.hypot(differences, twice_b) / 2.0).tolist()
    return [math.sqrt((half + spread) / (half - spread)) for half, spread in zip(halves, spreads, strict=True)]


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
