"""Marker images drawn exactly: a printed marker (with its white margin) seen through a
homography, each pixel the mean of supersample x supersample point samples, so tests and
benchmarks know every corner to far better than the extractor's precision."""

from __future__ import annotations

import cv2
import numpy as np

from .dictionaries import marker_bits, marker_cells


def draw_marker(image: np.ndarray, name: str, marker_id: int, corners, supersample: int = 4,
                margin_cells: float = 1.0, white: float = 235.0, black: float = 20.0) -> None:
    """Paint marker `marker_id` of dictionary `name` into the float grey `image` (H, W) in place,
    its black square's corners 0-3 (top-left, top-right, bottom-right, bottom-left as printed) at
    `corners` (4, 2) px (pixel (i, j) centred at (j + 0.5, i + 0.5)), with a white margin of
    `margin_cells` cells around it."""
    cells = marker_cells(name)
    bits = marker_bits(name, marker_id)
    square = np.array([[0, 0], [cells, 0], [cells, cells], [0, cells]], np.float64)
    to_image = cv2.getPerspectiveTransform(square.astype(np.float32), np.asarray(corners, np.float32)).astype(float)
    to_marker = np.linalg.inv(to_image)
    outline = np.array([[-margin_cells, -margin_cells], [cells + margin_cells, -margin_cells],
                        [cells + margin_cells, cells + margin_cells], [-margin_cells, cells + margin_cells]])
    ends = cv2.perspectiveTransform(outline.reshape(-1, 1, 2), to_image).reshape(-1, 2)
    height, width = image.shape
    x0, y0 = max(int(np.floor(ends[:, 0].min())) - 1, 0), max(int(np.floor(ends[:, 1].min())) - 1, 0)
    x1, y1 = min(int(np.ceil(ends[:, 0].max())) + 1, width), min(int(np.ceil(ends[:, 1].max())) + 1, height)
    if x1 <= x0 or y1 <= y0:
        return
    k = supersample
    u = x0 + (np.arange((x1 - x0) * k) + 0.5) / k
    v = y0 + (np.arange((y1 - y0) * k) + 0.5) / k
    uu, vv = np.meshgrid(u, v)
    w = to_marker[2, 0] * uu + to_marker[2, 1] * vv + to_marker[2, 2]
    px = (to_marker[0, 0] * uu + to_marker[0, 1] * vv + to_marker[0, 2]) / w
    py = (to_marker[1, 0] * uu + to_marker[1, 1] * vv + to_marker[1, 2]) / w
    reach = cells + margin_cells
    in_margin = (px >= -margin_cells) & (px < reach) & (py >= -margin_cells) & (py < reach)
    in_square = (px >= 0) & (px < cells) & (py >= 0) & (py < cells)
    col, row = np.clip(np.floor(px), 0, cells - 1).astype(int), np.clip(np.floor(py), 0, cells - 1).astype(int)
    is_white = np.where(in_square, bits[row, col], True)
    samples = image[y0:y1, x0:x1].repeat(k, axis=0).repeat(k, axis=1).astype(float)
    samples = np.where(in_margin, np.where(is_white, white, black), samples)
    image[y0:y1, x0:x1] = samples.reshape(y1 - y0, k, x1 - x0, k).mean(axis=(1, 3))


def marker_frame(shape: tuple[int, int], markers: dict[int, np.ndarray], name: str = "apriltag_36h11",
                 background: float = 40.0, noise_std: float = 0.0, supersample: int = 4,
                 rng: np.random.Generator | None = None) -> np.ndarray:
    """A grey uint8 image (H, W) of the markers {id: corners (4, 2) px} on a flat background."""
    image = np.full(shape, background, dtype=float)
    for marker_id, corners in markers.items():
        draw_marker(image, name, marker_id, corners, supersample)
    if noise_std > 0:
        image += (rng if rng is not None else np.random.default_rng(0)).normal(0.0, noise_std, image.shape)
    return np.clip(np.rint(image), 0, 255).astype(np.uint8)


def square_corners(centre: tuple[float, float], side: float, roll_deg: float = 0.0) -> np.ndarray:
    """Corners 0-3 (4, 2) px of a square of `side` px centred at `centre`, rolled by roll_deg
    (clockwise on screen, v pointing down)."""
    a = np.radians(roll_deg)
    rotation = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    unit = np.array([[-0.5, -0.5], [0.5, -0.5], [0.5, 0.5], [-0.5, 0.5]]) * side
    return unit @ rotation.T + np.asarray(centre, float)
