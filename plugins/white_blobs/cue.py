"""The observable labelling cue, and picking the N dots out of a scene with other bright blobs.

Label convention (labels are 1-based in messages, 0-based indices in code):
- dot 1 is the blob with the largest integrated intensity (its "mass", proportional to its area),
  and only when that is at least `size_ratio_min` times the second largest;
- dots 2..N follow dot 1 counter-clockwise **as the image is seen on a screen** (u right, v down),
  by polar angle about the mean of all N centroids. In image coordinates that is increasing
  atan2(-(v - v_c), u - u_c); equivalently, the polygon p1, p2, ..., pN has a negative shoelace
  area sum(u_i v_(i+1) - u_(i+1) v_i) in (u, v-down) coordinates.
The cyclic order of points about their centroid survives in-plane rotation, translation, scale
and moderate perspective, so the goal image and a rolled start image agree on the labels.

Dots 2..N are alike in size, so within size_ratio_min of each other (else one of them could pass
for dot 1), and dot 1 is at most size_ratio_max times the smallest of them: that is what lets a
lamp, a speck or a second target be told from the dots when more than N blobs pass the gates.
"""

from __future__ import annotations

import math
from itertools import combinations

import numpy as np

from .centroid import where
from .config import WhiteBlobsConfig
from .measure import Blob

# More candidates than this and trying every N of them costs more than a frame is worth; a scene
# that bright is reported, not searched.
MAX_CANDIDATES = 12

# A clipped dot's extent can exceed the largest whole dot's only through perspective across the
# image; 1.5x is far beyond what a tilt of the board gives, and far below a robot link's sliver.
CLIPPED_EXTENT_RATIO = 1.5


def ccw_order(points: np.ndarray, first: int) -> np.ndarray:
    """Indices of `points` starting at `first`, then counter-clockwise on screen about their centroid.

    points : ndarray, shape (K, 2), (u, v) with v down
    """
    offsets = points - points.mean(axis=0)
    screen_angle = np.arctan2(-offsets[:, 1], offsets[:, 0])  # v down, so flip it for a y-up angle
    after_first = np.mod(screen_angle - screen_angle[first], 2.0 * np.pi)
    after_first[first] = -1.0  # first stays first
    return np.argsort(after_first, kind="stable")


def in_ccw_order(points: list[tuple[float, float]]) -> bool:
    """Whether points (u, v) are in counter-clockwise order on screen about their centroid, from the first."""
    # Plain Python but for the angles (numpy's arctan2 and math.atan2 differ in the last bit):
    # the same numbers as the numpy of ccw_order, at a fraction of the calls.
    mean_u = mean_v = 0.0
    for u, v in points:
        mean_u, mean_v = mean_u + u, mean_v + v
    mean_u, mean_v = mean_u / len(points), mean_v / len(points)
    screen_angle = np.arctan2([mean_v - v for _, v in points], [u - mean_u for u, _ in points]).tolist()
    after_first = [(angle - screen_angle[0]) % (2.0 * math.pi) for angle in screen_angle[1:]]
    return all(a < b for a, b in zip(after_first, after_first[1:], strict=False))


def smallest_angle_gap_deg(points: np.ndarray) -> float:
    """Smallest difference in polar angle between any two points about their centroid, degrees."""
    offsets = points - points.mean(axis=0)
    angles = np.sort(np.arctan2(offsets[:, 1], offsets[:, 0]))
    gaps = np.diff(np.concatenate([angles, angles[:1] + 2.0 * np.pi]))
    return float(np.degrees(gaps.min()))


def label_by_cue(blobs: list[Blob], config: WhiteBlobsConfig) -> tuple[np.ndarray | None, str | None]:
    """Order exactly N usable blobs by the size cue and the on-screen counter-clockwise rule.

    Returns (order, None) with order[i] the index in `blobs` of dot i + 1, or (None, problem).
    """
    masses = np.array([blob.mass for blob in blobs])
    by_mass = np.argsort(-masses, kind="stable")
    if len(blobs) >= 2:
        ratio = masses[by_mass[0]] / max(masses[by_mass[1]], 1e-12)
        if ratio < config.size_ratio_min:
            return None, (f"blob sizes are ambiguous: largest / second-largest intensity-weighted area "
                          f"{ratio:.2f} < size_ratio_min {config.size_ratio_min:g}, so dot 1 is unknown")
    points = np.array([blob.position for blob in blobs])
    if len(blobs) >= 3:
        gap = smallest_angle_gap_deg(points)
        if gap < config.min_angle_gap_deg:
            return None, (f"two blobs are only {gap:.1f} deg apart around the blobs' centroid "
                          f"(< min_angle_gap_deg {config.min_angle_gap_deg:g}): their order is ambiguous")
    problem = size_problem(masses[by_mass], config)
    if problem:
        return None, problem
    return ccw_order(points, int(by_mass[0])), None


def size_problem(masses_descending: np.ndarray, config: WhiteBlobsConfig) -> str | None:
    """Why blobs of these masses (largest first) are not the dots' sizes, or None if they could be."""
    if len(masses_descending) < 2:
        return None
    largest, small = masses_descending[0], masses_descending[1:]
    spread = small[0] / max(small[-1], 1e-12)
    if spread >= config.size_ratio_min:
        return (f"blobs 2..N differ in size {spread:.2f}x (>= size_ratio_min {config.size_ratio_min:g}): "
                f"they are not all small dots")
    ratio = largest / max(small[-1], 1e-12)
    if ratio > config.size_ratio_max:
        return (f"the largest blob is {ratio:.1f}x the smallest (> size_ratio_max {config.size_ratio_max:g}): "
                f"not dot 1 and the small dots")
    return None


def pick_dots(good: list[Blob], config: WhiteBlobsConfig) -> tuple[list[Blob] | None, str | None]:
    """The N dots in label order, from N or more usable blobs, when exactly one choice of N of them
    fits the cue (sizes and order); else (None, problem). Fewer than N blobs: (None, None)."""
    count = config.count
    if len(good) < count:
        return None, None
    if len(good) == count:
        order, problem = label_by_cue(good, config)
        return (None, problem) if order is None else ([good[i] for i in order], None)
    if len(good) > MAX_CANDIDATES:
        return None, f"{len(good)} blobs pass the gates (> {MAX_CANDIDATES}): too many to pick {count} dots from"
    fits = []
    for subset in combinations(good, count):
        order, _ = label_by_cue(list(subset), config)
        if order is not None:
            fits.append([subset[i] for i in order])
    if len(fits) == 1:
        return fits[0], None
    found = f"{len(good)} blobs pass the gates, expected {count}: at {where(blob.position for blob in good)}; "
    return None, found + (f"{len(fits)} choices of {count} of them fit the dots' sizes and order, so which are "
                          f"extra is unknown" if fits else f"no {count} of them have the dots' sizes and order")


def could_be_clipped_dots(border: list[Blob], good: list[Blob]) -> list[Blob]:
    """The border blobs that may be dots cut by the image edge. A clipped dot only loses area, and
    its chord and depth never exceed its diameter, so a border blob with more intensity-weighted
    area than every whole blob, or longer than every whole blob is wide (a robot link, a lamp at
    the edge of the view), is not one: with N whole blobs in view it leaves the cue unambiguous."""
    largest = max((blob.mass for blob in good), default=np.inf)
    widest = max((max(blob.bbox[2:]) for blob in good), default=np.inf)
    return [blob for blob in border
            if blob.mass <= largest and max(blob.bbox[2:]) <= CLIPPED_EXTENT_RATIO * widest]
