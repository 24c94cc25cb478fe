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


def _cross(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Row-wise cross products of (N, 3) arrays (np.cross costs ~25 us a call in axis bookkeeping)."""
    return np.column_stack([x[:, 1] * y[:, 2] - x[:, 2] * y[:, 1], x[:, 2] * y[:, 0] - x[:, 0] * y[:, 2],
                            x[:, 0] * y[:, 1] - x[:, 1] * y[:, 0]])


def _plane_axes(normal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors spanning the plane normal to each unit vector: (N, 3) each for normals
    (N, 3), or (3,) each for one normal (3,)."""
    normals = np.atleast_2d(normal)
    helper = np.where(np.abs(normals[:, :1]) < 0.9, [[1.0, 0, 0]], [[0, 1.0, 0]])
    a = _cross(normals, helper)
    a /= np.linalg.norm(a, axis=1, keepdims=True)
    b = _cross(normals, a)
    return (a[0], b[0]) if np.ndim(normal) == 1 else (a, b)


def disc_images(centers: np.ndarray, normals: np.ndarray, radii: np.ndarray, K: Intrinsics) -> DiscImages:
    """The images of discs with centres (N, 3) m and unit normals (N, 3) in the optical frame
    and radii (N,) m, seen through intrinsics K."""
    C = np.atleast_2d(np.asarray(centers, float))
    n = np.atleast_2d(np.asarray(normals, float))
    n = n / np.linalg.norm(n, axis=1, keepdims=True)
    r = np.broadcast_to(np.asarray(radii, float), (len(C),))
    nearest = C[:, 2] - r * np.sqrt(np.clip(1 - n[:, 2] ** 2, 0, None))
    a, b = _plane_axes(n)
    H = K.matrix @ np.stack([r[:, None] * a, r[:, None] * b, C], axis=-1)  # (N, 3, 3)
    dual = np.einsum("nij,j,nkj->nik", H, [1.0, 1.0, -1.0], H)  # M*, up to scale
    P = C[:, 2:3] * C - (r * r)[:, None] * ([0, 0, 1.0] - n[:, 2:3] * n)
    with np.errstate(divide="ignore", invalid="ignore"):
        centroid = np.column_stack([K.fx * P[:, 0] / P[:, 2] + K.cx, K.fy * P[:, 1] / P[:, 2] + K.cy])
        (u_min, u_max), (v_min, v_max) = _tangents(dual, 0), _tangents(dual, 1)
        box = np.column_stack([u_min, v_min, u_max, v_max])
        radius = _radius(dual)
        tilt = np.arccos(np.minimum(1.0, np.abs(np.sum(n * C, axis=1)) / np.linalg.norm(C, axis=1)))
    behind = nearest <= 0
    for values in (centroid, box, radius, tilt):
        values[behind] = np.nan
    return DiscImages(centroid, box, radius, tilt, nearest)


def _radius(dual: np.ndarray) -> np.ndarray:
    """sqrt(area / pi) (N,) of the ellipses with dual matrices (N, 3, 3): the point conic is the
    adjugate (no inverse: a disc seen very small makes its dual nearly singular), and the area
    pi |det M| / det(M_2x2)^1.5 does not depend on the conic's scale."""
    c0, c1, c2 = dual[:, :, 0], dual[:, :, 1], dual[:, :, 2]
    conic = np.stack([_cross(c1, c2), _cross(c2, c0), _cross(c0, c1)], axis=1)
    block = conic[:, 0, 0] * conic[:, 1, 1] - conic[:, 0, 1] * conic[:, 1, 0]
    return np.sqrt(np.abs(np.linalg.det(conic)) / block**1.5)


def _tangents(dual: np.ndarray, axis: int) -> tuple[np.ndarray, np.ndarray]:
    """The lines u = c (axis 0) or v = c (axis 1) tangent to each conic with dual matrices
    (N, 3, 3): the roots of M*_22 c^2 - 2 M*_k2 c + M*_kk = 0, smaller first, (N,) each."""
    a, half_b, c = dual[:, 2, 2], dual[:, axis, 2], dual[:, axis, axis]
    root = np.sqrt(np.maximum(half_b * half_b - a * c, 0.0))
    first, second = (half_b - root) / a, (half_b + root) / a
    return np.minimum(first, second), np.maximum(first, second)
