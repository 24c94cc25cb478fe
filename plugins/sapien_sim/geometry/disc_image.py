"""Where a flat disc lands in a pinhole image: the projected ellipse's area centroid, bounding
box, size and tilt (float64, no SAPIEN).

Under perspective a disc becomes an ellipse whose centre is not the projection of the disc's
centre: the near half of the disc is imaged larger. A blob detector measures the area centroid
of the imaged blob, which for an ellipse is its centre; that is what `disc_images` returns.

The disc of centre C, unit normal n and radius r (optical frame) is the image of the unit circle
of its plane under H = K [r a, r b, C] (a, b orthonormal in the plane). The circle's conic
Q = diag(1, 1, -1) maps to the dual conic M* = H Q H^T; its centre is the pole of the line at
infinity, M* e3, which works out to the projection of  C_z C - r^2 (e_z - n_z n).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .camera_spec import Intrinsics


@dataclass(frozen=True)
class DiscImages:
    """N discs in one image. centroid (N, 2) px [u, v]; box (N, 4) px [u_min, v_min, u_max, v_max]
    of the ellipse; radius_px (N,): sqrt(area / pi) of the ellipse; tilt_rad (N,): the angle between
    the disc's normal and its line of sight; nearest_m (N,): the smallest depth of any point of
    the disc. Rows of a disc not wholly in front of the camera (nearest_m <= 0) are NaN but
    nearest_m."""

    centroid: np.ndarray
    box: np.ndarray
    radius_px: np.ndarray
    tilt_rad: np.ndarray
    nearest_m: np.ndarray


def _plane_axes(normal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors (3,) spanning the plane normal to the unit vector `normal`."""
    helper = np.array([1.0, 0, 0]) if abs(normal[0]) < 0.9 else np.array([0, 1.0, 0])
    a = np.cross(normal, helper)
    a /= np.linalg.norm(a)
    return a, np.cross(normal, a)


def disc_images(centers: np.ndarray, normals: np.ndarray, radii: np.ndarray, K: Intrinsics) -> DiscImages:
    """The images of discs with centres (N, 3) m and unit normals (N, 3) in the optical frame
    and radii (N,) m, seen through intrinsics K."""
    centers, normals = np.atleast_2d(np.asarray(centers, float)), np.atleast_2d(np.asarray(normals, float))
    radii = np.broadcast_to(np.asarray(radii, float), (len(centers),))
    count = len(centers)
    nan = np.full(count, np.nan)
    centroid, box, radius_px, tilt = np.full((count, 2), np.nan), np.full((count, 4), np.nan), nan.copy(), nan.copy()
    nearest = centers[:, 2] - radii * np.sqrt(np.clip(1 - normals[:, 2] ** 2, 0, None))
    camera = K.matrix
    for i in np.flatnonzero(nearest > 0):
        C, n, r = centers[i], normals[i] / np.linalg.norm(normals[i]), radii[i]
        a, b = _plane_axes(n)
        H = camera @ np.column_stack([r * a, r * b, C])
        dual = H @ np.diag([1.0, 1.0, -1.0]) @ H.T  # M*, up to scale
        P = C[2] * C - r * r * (np.array([0, 0, 1.0]) - n[2] * n)
        centroid[i] = [K.fx * P[0] / P[2] + K.cx, K.fy * P[1] / P[2] + K.cy]
        (u_min, u_max), (v_min, v_max) = _tangents(dual, 0), _tangents(dual, 1)
        box[i] = [u_min, v_min, u_max, v_max]
        radius_px[i] = _radius(dual)
        tilt[i] = math.acos(min(1.0, abs(n @ C) / np.linalg.norm(C)))
    return DiscImages(centroid, box, radius_px, tilt, nearest)


def _radius(dual: np.ndarray) -> float:
    """sqrt(area / pi) of the ellipse with dual matrix `dual`: its point conic is the adjugate
    (no inverse: a disc seen very small makes `dual` nearly singular), and the area
    pi |det M| / det(M_2x2)^1.5 does not depend on the conic's scale."""
    c0, c1, c2 = dual.T
    conic = np.array([np.cross(c1, c2), np.cross(c2, c0), np.cross(c0, c1)])
    block = conic[0, 0] * conic[1, 1] - conic[0, 1] * conic[1, 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        return float(np.sqrt(abs(np.linalg.det(conic)) / block**1.5))


def _tangents(dual: np.ndarray, axis: int) -> tuple[float, float]:
    """The two lines u = c (axis 0) or v = c (axis 1) tangent to the conic with dual matrix
    `dual`: the roots of M*_22 c^2 - 2 M*_k2 c + M*_kk = 0, smaller first."""
    a, half_b, c = dual[2, 2], dual[axis, 2], dual[axis, axis]
    root = math.sqrt(max(half_b * half_b - a * c, 0.0))
    low, high = (half_b - root) / a, (half_b + root) / a
    return (low, high) if low <= high else (high, low)
