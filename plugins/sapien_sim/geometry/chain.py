"""Float64 kinematics of a serial URDF chain (forward kinematics and body Jacobian).

Why our own: SAPIEN's link poses and its pinocchio model work in float32, which limits finite
differences to eps >= 1e-3 rad and puts ~1e-4 px of rounding into ground truth. Ground truth and
the scenario IK use this exact float64 chain instead; tests check it against SAPIEN's link pose
and pinocchio's Jacobian.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass

import numpy as np


def transform(xyz=(0.0, 0.0, 0.0), rpy=(0.0, 0.0, 0.0)) -> np.ndarray:
    """4x4 homogeneous transform of a URDF origin: Trans(xyz) * Rz(y) Ry(p) Rx(r)."""
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    T = np.eye(4)
    T[:3, :3] = [[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                 [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                 [-sp, cp * sr, cp * cr]]
    T[:3, 3] = xyz
    return T


def axis_rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    """4x4 rotation by `angle` rad about the unit vector `axis` (Rodrigues)."""
    return _rodrigues(rotation_terms(axis), angle)


def rotation_terms(axis: np.ndarray) -> tuple[list[float], list[float]]:
    """The cross-product matrix K of the unit vector `axis` and K @ K, row by row as Python
    floats: Rodrigues' terms that do not depend on the angle (a chain computes them once per joint)."""
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return K.reshape(-1).tolist(), (K @ K).reshape(-1).tolist()


_EYE3 = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)


def _rodrigues(terms: tuple[list[float], list[float]], angle: float) -> np.ndarray:
    """I + sin(angle) K + (1 - cos(angle)) K K as a 4x4 transform, in Python floats (a chain
    builds one per joint per pass; numpy's cost here is per call, not per element)."""
    K, KK = terms
    s, c = math.sin(angle), 1 - math.cos(angle)
    r = [e + s * k + c * kk for e, k, kk in zip(_EYE3, K, KK, strict=True)]
    return np.array([[r[0], r[1], r[2], 0.0], [r[3], r[4], r[5], 0.0], [r[6], r[7], r[8], 0.0],
                     [0.0, 0.0, 0.0, 1.0]])


@dataclass(frozen=True)
class ChainJoint:
    name: str
    origin: np.ndarray  # (4, 4) in the parent link frame
    axis: np.ndarray | None  # (3,) unit, None for a fixed joint
    lower: float = -math.inf
    upper: float = math.inf
    velocity: float = math.inf
    effort: float = math.inf


def _child(joint: ET.Element, tag: str) -> ET.Element:
    found = joint.find(tag)
    if found is None:
        raise ValueError(f"URDF joint {joint.get('name')!r} has no <{tag}>")
    return found


class SerialChain:
    """The joints from the URDF root to `tip_link`, with revolute joints as the variables."""

    def __init__(self, urdf_text: str, tip_link: str):
        root = ET.fromstring(urdf_text)
        by_child = {_child(j, "child").get("link"): j for j in root.findall("joint")}
        if tip_link not in {link.get("name") for link in root.findall("link")}:
            raise ValueError(f"URDF has no link named {tip_link!r}")
        path, link = [], tip_link
        while link in by_child:
            joint = by_child[link]
            path.append(self._parse_joint(joint))
            link = _child(joint, "parent").get("link")
        self.root_link, self.tip_link = link, tip_link
        self.joints: list[ChainJoint] = path[::-1]
        self.active = [j for j in self.joints if j.axis is not None]
        self._rotation_terms = [None if j.axis is None else rotation_terms(j.axis) for j in self.joints]
        # the last forward pass, by (q, base): a trial's camera and its ground truth ask for the
        # same joints each step (one tuple, replaced whole: safe across threads)
        self._last: tuple[bytes, tuple] | None = None

    @staticmethod
    def _parse_joint(element) -> ChainJoint:
        kind, name = element.get("type"), element.get("name")
        if kind not in ("revolute", "continuous", "fixed"):
            raise ValueError(f"joint {name!r}: type {kind!r} not supported (revolute, continuous, fixed)")
        o = element.find("origin")
        xyz = [float(v) for v in (o.get("xyz", "0 0 0") if o is not None else "0 0 0").split()]
        rpy = [float(v) for v in (o.get("rpy", "0 0 0") if o is not None else "0 0 0").split()]
        if kind == "fixed":
            return ChainJoint(name, transform(xyz, rpy), None)
        a = element.find("axis")
        axis = np.array([float(v) for v in (a.get("xyz") if a is not None else "1 0 0").split()])
        lim = element.find("limit")
        get = (lambda key, default: float(lim.get(key, default))) if lim is not None else (lambda key, default: default)
        revolute = kind == "revolute"
        lower, upper = (get("lower", -math.inf), get("upper", math.inf)) if revolute else (-math.inf, math.inf)
        return ChainJoint(name, transform(xyz, rpy), axis / np.linalg.norm(axis), lower, upper,
                          get("velocity", math.inf), get("effort", math.inf))

    @property
    def n(self) -> int:
        return len(self.active)

    @property
    def names(self) -> list[str]:
        return [j.name for j in self.active]

    @property
    def lower(self) -> np.ndarray:
        return np.array([j.lower for j in self.active])

    @property
    def upper(self) -> np.ndarray:
        return np.array([j.upper for j in self.active])

    def _frames(self, q: np.ndarray, base: np.ndarray | None):
        """Tip pose and, per active joint, (axis in world, joint origin in world); the caller
        must not change them (they are kept for the next call at the same q and base)."""
        q = np.asarray(q, dtype=float)
        if q.shape != (self.n,):
            raise ValueError(f"joint positions: expected shape ({self.n},), got {q.shape}")
        key = q.tobytes() + (b"" if base is None else np.asarray(base, dtype=float).tobytes())
        last = self._last
        if last is not None and last[0] == key:
            return last[1]
        frames = self._forward(q, base)
        self._last = (key, frames)
        return frames

    def _forward(self, q: np.ndarray, base: np.ndarray | None):
        T, axes, k = np.eye(4) if base is None else np.array(base, dtype=float), [], 0
        for joint, terms in zip(self.joints, self._rotation_terms, strict=True):
            T = T @ joint.origin
            if terms is not None and joint.axis is not None:
                axes.append((T[:3, :3] @ joint.axis, T[:3, 3].copy()))
                T = T @ _rodrigues(terms, q[k])
                k += 1
        return T, axes

    def tip_pose(self, q: np.ndarray, base: np.ndarray | None = None) -> np.ndarray:
        """Pose (4, 4) of the tip link for joint positions q (n,), given the root pose `base` (default identity)."""
        return self._frames(q, base)[0].copy()

    def body_jacobian(self, q: np.ndarray, base: np.ndarray | None = None) -> np.ndarray:
        """Body Jacobian (6, n) of the tip: rows [v; w], the tip origin's linear and the angular
        velocity, both expressed in the tip frame (pinocchio's LOCAL convention)."""
        return self.pose_and_body_jacobian(q, base)[1]

    def pose_and_body_jacobian(self, q: np.ndarray, base: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Tip pose (4, 4) and body Jacobian (6, n) from one forward pass."""
        T, axes = self._frames(q, base)
        w = np.array([axis for axis, _ in axes]).T  # (3, n) joint axes in world
        p = np.array([origin for _, origin in axes]).T
        v = np.cross(w.T, (T[:3, 3:4] - p).T).T
        R = T[:3, :3]
        return T.copy(), np.vstack([R.T @ v, R.T @ w])
