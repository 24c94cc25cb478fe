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


def disc_images(centers: np.ndarray, normals: np.ndarray, radii: np.ndarray, K: Intrinsics) -> DiscImages:
    """The images of discs with centres (N, 3) m and unit normals (N, 3) in the optical frame
    and radii (N,) m, seen through intrinsics K.

    Computed one disc at a time in Python floats: a trial calls this every frame for a handful of
    discs, where numpy's cost is per call (~100 calls of a few us), not per element."""
    C = np.atleast_2d(np.asarray(centers, float))
    normals = np.atleast_2d(np.asarray(normals, float))
    radii = np.broadcast_to(np.asarray(radii, float), (len(C),))
    rows = [_disc_image(center, normal, radius, K)
            for center, normal, radius in zip(C.tolist(), normals.tolist(), radii.tolist(), strict=True)]
    values = np.array(rows, float).reshape(len(C), 9)
    return DiscImages(values[:, 0:2], values[:, 2:6], values[:, 6], values[:, 7], values[:, 8])


NAN_IMAGE = (math.nan,) * 8


def _disc_image(center: list[float], normal: list[float], r: float, K: Intrinsics) -> tuple:
    """One disc's (u, v, u_min, v_min, u_max, v_max, radius_px, tilt_rad, nearest_m)."""
    (X, Y, Z), (nx, ny, nz) = center, normal
    norm = math.sqrt(nx * nx + ny * ny + nz * nz)
    nx, ny, nz = nx / norm, ny / norm, nz / norm
    nearest = Z - r * math.sqrt(max(1 - nz * nz, 0.0))
    if nearest <= 0:
        return (*NAN_IMAGE, nearest)
    (ax, ay, az), (bx, by, bz) = plane_axes(nx, ny, nz)
    # H = K [r a, r b, C] by columns (K has no skew); the dual conic M* = h0 h0^T + h1 h1^T - h2 h2^T
    fx, fy, cx, cy = K.fx, K.fy, K.cx, K.cy
    h0 = (r * (fx * ax + cx * az), r * (fy * ay + cy * az), r * az)
    h1 = (r * (fx * bx + cx * bz), r * (fy * by + cy * bz), r * bz)
    h2 = (fx * X + cx * Z, fy * Y + cy * Z, Z)
    def dual(i: int, j: int) -> float:
        return h0[i] * h0[j] + h1[i] * h1[j] - h2[i] * h2[j]
    m00, m01, m02, m11, m12, m22 = dual(0, 0), dual(0, 1), dual(0, 2), dual(1, 1), dual(1, 2), dual(2, 2)
    rr = r * r  # the centroid's ray P = C_z C - r^2 (e_z - n_z n)
    Px, Py, Pz = Z * X + rr * nz * nx, Z * Y + rr * nz * ny, Z * Z - rr * (1 - nz * nz)
    u_min, u_max = _tangents(m22, m02, m00)
    v_min, v_max = _tangents(m22, m12, m11)
    tilt = math.acos(min(1.0, abs(nx * X + ny * Y + nz * Z) / math.sqrt(X * X + Y * Y + Z * Z)))
    return (fx * Px / Pz + cx, fy * Py / Pz + cy, u_min, v_min, u_max, v_max,
            _radius(m00, m01, m02, m11, m12, m22), tilt, nearest)


def plane_axes(nx: float, ny: float, nz: float) -> tuple[tuple, tuple]:
    """Two unit vectors a = n x e / |n x e|, b = n x a spanning the plane normal to the unit n
    (e the x axis, or the y axis when n is near the x axis)."""
    ax, ay, az = (0.0, nz, -ny) if abs(nx) < 0.9 else (-nz, 0.0, nx)
    norm = math.sqrt(ax * ax + ay * ay + az * az)
    ax, ay, az = ax / norm, ay / norm, az / norm
    return (ax, ay, az), (ny * az - nz * ay, nz * ax - nx * az, nx * ay - ny * ax)


def _radius(m00: float, m01: float, m02: float, m11: float, m12: float, m22: float) -> float:
    """sqrt(area / pi) of the ellipse with dual conic M* (its upper triangle). The point conic is
    the adjugate A (no inverse: a disc seen very small makes its dual nearly singular); the area
    pi |det A|^(1/2) / det(A_2x2)^(3/2) does not depend on the conic's scale, and det A = det(M*)^2."""
    a00, a01, a02 = m11 * m22 - m12 * m12, m02 * m12 - m01 * m22, m01 * m12 - m02 * m11
    a11 = m00 * m22 - m02 * m02
    det = m00 * a00 + m01 * a01 + m02 * a02
    block = a00 * a11 - a01 * a01
    return abs(det) / block**0.75 if block > 0 else math.nan


def _tangents(a: float, half_b: float, c: float) -> tuple[float, float]:
    """The two lines u = t (or v = t) tangent to a conic with dual entries M*_22 = a, M*_k2 =
    half_b, M*_kk = c: the roots of a t^2 - 2 half_b t + c = 0, smaller first."""
    root = math.sqrt(max(half_b * half_b - a * c, 0.0))
    first, second = (half_b - root) / a, (half_b + root) / a
    return min(first, second), max(first, second)
