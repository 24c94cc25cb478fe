"""The values passed between stages. Each carries a timestamp (seconds on the pipeline clock)
and a sequence number, so readers can tell fresh data from stale data.

Units everywhere: joint angles in rad, joint velocities in rad/s, image coordinates in px with
the origin at the top-left corner of the top-left pixel (pixel (row i, col j) is centred at
(j + 0.5, i + 0.5)).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


def as_vector(value, size: int, what: str) -> np.ndarray:
    """Return `value` as a finite float64 vector of shape (size,) or raise ValueError saying why."""
    array = np.asarray(value, dtype=float)
    if array.shape != (size,):
        raise ValueError(f"{what}: expected shape ({size},), got {array.shape}")
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{what}: contains non-finite values {array.tolist()}")
    return array


def clamp_preserving_direction(u: np.ndarray, limits: np.ndarray) -> np.ndarray:
    """Scale u (n,) down as a whole so that every |u_i| <= limits_i: the motion keeps its
    direction in joint space (and so its straight image path), only slower, unlike per-joint
    clipping. Shared by the controller and the arm drivers."""
    worst = float(np.max(np.abs(u) / limits, initial=0.0))
    return u / worst if worst > 1.0 else u


@dataclass(frozen=True)
class Frame:
    """One camera image.

    image : ndarray, shape (H, W) or (H, W, 3), uint8 (grey or BGR)
    """

    image: np.ndarray
    timestamp: float
    seq: int


@dataclass(frozen=True)
class Features:
    """Image features of N labelled points.

    f : ndarray, shape (m,), m = 2N, ordered [u1, v1, u2, v2, ...] in px
    valid : ndarray, shape (N,), bool; a point that is not valid has undefined coordinates
    lost_reason : why points are missing or unreliable, None when all are valid
    """

    f: np.ndarray
    valid: np.ndarray
    timestamp: float
    seq: int
    frame_seq: int = -1
    lost_reason: str | None = None

    @property
    def all_valid(self) -> bool:
        return bool(np.all(self.valid))

    @property
    def points(self) -> np.ndarray:
        """The points as an array of shape (N, 2)."""
        return self.f.reshape(-1, 2)


@dataclass(frozen=True)
class JointState:
    """Joint positions q (n,) in rad and velocities q_dot (n,) in rad/s."""

    q: np.ndarray
    q_dot: np.ndarray
    timestamp: float
    seq: int


@dataclass(frozen=True)
class JacobianEstimate:
    """Estimated joint-image Jacobian J_hat, shape (m, n), px/rad: df ~= J_hat dq."""

    J: np.ndarray
    timestamp: float
    seq: int
    updates: int = 0


@dataclass(frozen=True)
class VelocityCommand:
    """Joint velocity command u (n,) in rad/s, as actually sent (after clamping).

    reason : why the command is zero or limited (None for a normal command)
    """

    u: np.ndarray
    timestamp: float
    seq: int
    reason: str | None = None


@dataclass(frozen=True)
class GroundTruth:
    """What only a simulator knows; recorded for scoring, never given to uncalibrated stages.

    cam2world : ndarray, shape (4, 4), pose of the OpenCV optical frame (z forward, x right, y down)
    features : ndarray, shape (m,), true projections of the target points in px
    jacobian : ndarray, shape (m, n), true joint-image Jacobian in px/rad
    """

    cam2world: np.ndarray
    features: np.ndarray
    jacobian: np.ndarray
    extra: dict = field(default_factory=dict)
