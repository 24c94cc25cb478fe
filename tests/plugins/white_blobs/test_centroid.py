"""The compiled measurement of one blob's window (plugins/white_blobs/_centroid.c) against a plain
numpy statement of what centroid.measure_blobs documents: the support dilated by pad, the ring's
median background, the weighted centroid and mass, the elongation of the blob's pixels."""

from __future__ import annotations

import subprocess
import sys

import cv2
import numpy as np
import pytest

from uvs_plugins.white_blobs._centroid import measure_window
from uvs_plugins.white_blobs.centroid import MIN_RING_PIXELS


def reference(grey, labels, origin, label, window, pad, image_background, min_ring_pixels=MIN_RING_PIXELS):
    """(u, v, mass, background, aspect), each step one whole-window numpy call."""
    x0, y0, x1, y1 = window
    ox, oy = origin
    pixels = grey[y0:y1, x0:x1].astype(np.float64)
    window_labels = labels[y0 - oy:y1 - oy, x0 - ox:x1 - ox]
    own, unclaimed = window_labels == label, window_labels == 0
    # (dilation ignores pixels beyond the window: OpenCV's default border for it)
    support = cv2.dilate(own.astype(np.uint8), np.ones((2 * pad + 1, 2 * pad + 1), np.uint8)).astype(bool)
    ring = unclaimed & ~support
    background = float(np.median(pixels[ring])) if ring.sum() >= min_ring_pixels else image_background
    weights = np.maximum(pixels - background, 0.0) * (support & (unclaimed | own))
    rows, columns = np.mgrid[y0:y1, x0:x1]
    mass = weights.sum()
    u = (weights * (columns + 0.5)).sum() / mass if mass > 0 else np.nan
    v = (weights * (rows + 0.5)).sum() / mass if mass > 0 else np.nan
    # Second moments of the blob's pixels, each a unit square (+ 1/12 on the diagonal).
    xs, ys = columns[own].astype(float), rows[own].astype(float)
    covariance = np.cov(np.stack([xs, ys]), bias=True) + np.eye(2) / 12.0
    smallest, largest = np.linalg.eigvalsh(covariance)
    return u, v, mass, background, float(np.sqrt(largest / smallest))


def random_case(rng):
    """A grey image with a few labelled blobs, and the window of one of them (clipped to the image)."""
    height, width = rng.integers(12, 60, 2)
    grey = rng.integers(0, 256, (height, width), dtype=np.uint8)
    if rng.random() < 0.5:
        grey = (grey // 32 + 20).astype(np.uint8)  # few grey levels: ties and even counts in the ring
    labels = np.zeros((height, width), np.int32)
    for k in range(1, rng.integers(2, 5)):
        y, x = rng.integers(0, height), rng.integers(0, width)
        h, w = rng.integers(1, 9, 2)
        labels[y:y + h, x:x + w] = k
        grey[y:y + h, x:x + w] = np.maximum(grey[y:y + h, x:x + w], 200)
    present = np.unique(labels[labels > 0])
    label = int(rng.choice(present))
    ys, xs = np.nonzero(labels == label)
    margin = int(rng.integers(0, 5))
    window = (max(xs.min() - margin, 0), max(ys.min() - margin, 0),
              min(xs.max() + 1 + margin, width), min(ys.max() + 1 + margin, height))
    return grey, labels, label, tuple(int(c) for c in window)


@pytest.mark.parametrize("seed", range(4))
def test_the_kernel_measures_what_the_numpy_statement_says(seed):
    rng = np.random.default_rng(seed)
    for _ in range(150):
        grey, labels, label, window = random_case(rng)
        pad, image_background = int(rng.choice([0, 1, 2, 3, 31])), float(rng.integers(0, 60)) / 2
        if rng.random() < 0.3:  # a labelling of a region of the image, as the tracking windows make
            ox, oy = window[0] - int(rng.integers(0, window[0] + 1)), window[1] - int(rng.integers(0, window[1] + 1))
            labels = labels[oy:, ox:]
        else:
            ox = oy = 0
        if rng.random() < 0.5:
            labels = labels.astype(np.uint8)
        elif rng.random() < 0.5:  # int32 labels past 255 (only the low byte would be wrong)
            labels, label = np.where(labels > 0, labels + 255, 0).astype(np.int32), label + 255
        expected = reference(grey, labels, (ox, oy), label, window, pad, image_background)
        got = measure_window(grey, labels, (ox, oy), label, window, pad, image_background, MIN_RING_PIXELS)
        np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-9, err_msg=f"window {window} pad {pad}")


def test_strided_views_are_read_as_they_are():
    rng = np.random.default_rng(9)
    grey, labels, label, window = random_case(rng)
    big_grey, big_labels = np.zeros((2 * grey.shape[0], 2 * grey.shape[1]), np.uint8), np.zeros(
        (2 * grey.shape[0], 2 * grey.shape[1]), np.int32)
    big_grey[::2, ::2], big_labels[::2, ::2] = grey, labels
    strided = measure_window(big_grey[::2, ::2], big_labels[::2, ::2], (0, 0), label, window, 2, 10.0, MIN_RING_PIXELS)
    assert strided == measure_window(grey, labels, (0, 0), label, window, 2, 10.0, MIN_RING_PIXELS)
    flipped = np.ascontiguousarray(grey.T).T  # Fortran order: columns contiguous
    assert measure_window(flipped, labels, (0, 0), label, window, 2, 10.0, MIN_RING_PIXELS) == strided


def test_windows_wider_than_a_32_bit_chunk_are_summed_whole():
    """Rows are summed in chunks of 1024 columns (32-bit sums): a window of 2,500 columns crosses two
    chunk boundaries, with the blob and another one on both sides of them."""
    rng = np.random.default_rng(3)
    grey = rng.integers(0, 40, (7, 2600), dtype=np.uint8)
    labels = np.zeros(grey.shape, np.int32)
    labels[2:5, 40:2480] = 700
    labels[1, 1000:1100] = 3
    grey[labels > 0] = rng.integers(150, 256, np.count_nonzero(labels), dtype=np.uint8)
    window = (37, 0, 2483, 7)
    np.testing.assert_allclose(measure_window(grey, labels, (0, 0), 700, window, 2, 20.0, MIN_RING_PIXELS),
                               reference(grey, labels, (0, 0), 700, window, 2, 20.0), rtol=1e-12, atol=1e-9)


def test_reversed_and_fortran_ordered_arrays_are_read_as_their_values():
    rng = np.random.default_rng(5)
    for _ in range(20):
        grey, labels, label, window = random_case(rng)
        h, w = grey.shape
        x0, y0, x1, y1 = window
        flipped = (w - x1, h - y1, w - x0, h - y0)  # the same window in the arrays turned by 180 degrees
        reversed_grey, reversed_labels = grey[::-1, ::-1], labels[::-1, ::-1]
        got = measure_window(reversed_grey, np.asfortranarray(reversed_labels), (0, 0), label, flipped, 2, 8.0, 8)
        assert got == measure_window(np.ascontiguousarray(reversed_grey), np.ascontiguousarray(reversed_labels),
                                     (0, 0), label, flipped, 2, 8.0, 8)


def test_a_small_ring_falls_back_on_the_image_background_and_no_mass_gives_nan():
    grey = np.full((5, 5), 40, np.uint8)
    labels = np.zeros((5, 5), np.int32)
    labels[1:4, 1:4] = 1
    u, v, mass, background, aspect = measure_window(grey, labels, (0, 0), 1, (0, 0, 5, 5), 1, 40.0, MIN_RING_PIXELS)
    assert background == 40.0  # the dilated blob covers the window: no ring at all
    assert mass == 0.0 and np.isnan(u) and np.isnan(v)
    assert aspect == pytest.approx(1.0)


@pytest.mark.parametrize("call, message", [
    (lambda g, lab: measure_window(g.astype(np.float32), lab, (0, 0), 1, (0, 0, 4, 4), 1, 0.0, 8), "grey must be"),
    (lambda g, lab: measure_window(g[None], lab, (0, 0), 1, (0, 0, 4, 4), 1, 0.0, 8), "grey must be"),
    (lambda g, lab: measure_window(g, lab.astype(np.int64), (0, 0), 1, (0, 0, 4, 4), 1, 0.0, 8), "labels must be"),
    (lambda g, lab: measure_window(g, lab, (0, 0), 1, (0, 0, 9, 4), 1, 0.0, 8), "outside"),
    (lambda g, lab: measure_window(g, lab, (-2147483000, 0), 1, (0, 0, 4, 4), 1, 0.0, 8), "outside"),
    (lambda g, lab: measure_window(g, lab, (0, 0), 1, (2, 2, 2, 4), 1, 0.0, 8), "is empty"),
    (lambda g, lab: measure_window(g, lab[1:, 1:], (1, 1), 1, (0, 0, 4, 4), 1, 0.0, 8), "outside"),
    (lambda g, lab: measure_window(g, lab, (0, 0), 1, (0, 0, 4, 4), 1, 0.3, 8), "whole or half grey level.*0.3"),
    (lambda g, lab: measure_window(g, lab, (0, 0), 1, (0, 0, 4, 4), 1, float("nan"), 8), "whole or half grey level"),
    (lambda g, lab: measure_window(g, lab, (0, 0), 1, (0, 0, 4, 4), -1, 0.0, 8), "pad"),
    (lambda g, lab: measure_window(g, lab, (0, 0), 0, (0, 0, 4, 4), 1, 0.0, 8), "label"),
    (lambda g, lab: measure_window(g, lab, (0, 0), 1, (0, 0, 4, 4), 1, 0.0, 0), "min_ring_pixels"),
    (lambda g, lab: measure_window(g, lab, (0, 0), 2, (0, 0, 4, 4), 1, 0.0, 8), "no pixel of label 2"),
])
def test_bad_arrays_windows_and_numbers_are_refused_with_what_is_wrong(call, message):
    grey, labels = np.zeros((6, 6), np.uint8), np.zeros((6, 6), np.int32)
    labels[1:3, 1:3] = 1
    with pytest.raises(ValueError, match=message):
        call(grey, labels)


def test_an_unbuilt_kernel_is_reported_with_how_to_build_it():
    blocked = ("import sys; sys.modules['uvs_plugins.white_blobs._centroid'] = None; "  # as if never compiled
               "import uvs_plugins.white_blobs")
    result = subprocess.run([sys.executable, "-c", blocked], capture_output=True, text=True)
    assert result.returncode != 0
    assert "the compiled blob measurement) is not built" in result.stderr
    assert "scripts/install-system.sh" in result.stderr
