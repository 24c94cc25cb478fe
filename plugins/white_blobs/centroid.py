"""Measuring blobs: shape gates, border test and the background-subtracted, intensity-weighted
centroid over a small window around each blob. The pixels of a window are handled in compiled
code (_centroid.c): a dot's window holds a few hundred pixels, and numpy's per-call cost, not the
pixels, would dominate.

Coordinates follow uvs_core.records: u right, v down, origin at the top-left corner of the
top-left pixel, so pixel (row i, col j) is centred at (j + 0.5, i + 0.5).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING, Literal

import numpy as np

from .config import WhiteBlobsConfig

try:
    from ._centroid import measure_window
except ImportError as error:  # a source tree never installed, or installed without a compiler
    raise ImportError("uvs_plugins.white_blobs._centroid (the compiled blob measurement) is not built: install "
                      "uvs from source with a C compiler and Python's headers (scripts/install-system.sh installs "
                      "them; then `pip install -e .` or scripts/install.sh)") from error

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
    mass : sum of background-subtracted intensity over the blob and its edge (see measure_blobs), grey levels x px;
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

    Over the component's measuring window (its bounding box grown by window_margin_px, clipped to
    the image; it must lie inside the labelled region, which the caller checks):
    - support: the component dilated by window_margin_px - 1 (a square), which takes in the
      anti-aliased edge pixels below the threshold and leaves at least a one-pixel ring of pure
      background at the window's edge;
    - background: the median grey level of the ring, the window's pixels outside the support and
      outside every component (the mean of the two middle ones for an even count), or
      `image_background` where the ring has fewer than MIN_RING_PIXELS pixels;
    - centroid and mass: the moments of max(grey - background, 0) over the support, less other
      components' pixels;
    - aspect: the elongation of the component's pixels, each a unit square.
    The same numbers whether a labelling covers the whole image or a tracking window. A blob with
    no mass (a fixed threshold below the background) has a NaN centroid. `image_background` is a
    whole or half grey level (an image's median is); anything else raises ValueError.
    """
    height, width = grey.shape
    margin = config.window_margin_px
    blobs = []
    for labelling, k in components:
        x, y, w, h, area = labelling.stats[k].tolist()
        window = measuring_window((x, y, w, h), margin, width, height)
        u, v, mass, background, aspect = measure_window(grey, labelling.labels, labelling.origin, k + 1, window,
                                                        margin - 1, image_background, MIN_RING_PIXELS)
        fill_ratio = area / float(w * h)
        status, note = classify(x, y, w, h, width, height, fill_ratio, aspect, config)
        blobs.append(Blob(u, v, area, mass, fill_ratio, aspect, background, (x, y, w, h), status, note))
    return blobs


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
