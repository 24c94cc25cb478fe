"""Numeric inverse kinematics of the float64 chain (damped least squares on the body Jacobian).

Used offline to derive the scenario's joint vectors and to sample benchmark starts; never by
the uncalibrated stages.
"""

from __future__ import annotations

import numpy as np

from .chain import SerialChain


def rotation_log(R: np.ndarray) -> np.ndarray:
    """Axis-angle vector (3,) of a rotation matrix (3, 3)."""
    cos = np.clip((np.trace(R) - 1) / 2, -1.0, 1.0)
    angle = np.arccos(cos)
    skew = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    if angle < 1e-9:
        return skew / 2
    if np.pi - angle < 1e-6:  # the skew part vanishes near pi: the axis is R's eigenvector of eigenvalue 1
        values, vectors = np.linalg.eigh((R + R.T) / 2)
        return angle * vectors[:, np.argmax(values)]
    return angle * skew / (2 * np.sin(angle))


def body_pose_error(T: np.ndarray, T_target: np.ndarray) -> np.ndarray:
    """Body-frame error (6,) [dp; dtheta] taking pose T (4, 4) to T_target (4, 4)."""
    R = T[:3, :3]
    return np.concatenate([R.T @ (T_target[:3, 3] - T[:3, 3]), rotation_log(R.T @ T_target[:3, :3])])


def solve_pose(chain: SerialChain, base: np.ndarray, target: np.ndarray, seed: np.ndarray,
               tol: float = 1e-11, max_iter: int = 200, damping: float = 1e-3) -> tuple[np.ndarray, bool]:
    """Joint positions q (n,) putting the chain's tip at `target` (4, 4, world), starting from
    `seed` (n,). Returns (q, converged); q stays within the chain's joint limits."""
    q = np.array(seed, dtype=float)
    lower, upper = chain.lower, chain.upper
    for _ in range(max_iter):
        err = body_pose_error(chain.tip_pose(q, base), target)
        if np.linalg.norm(err) < tol:
            return q, True
        J = chain.body_jacobian(q, base)
        step = J.T @ np.linalg.solve(J @ J.T + damping**2 * np.eye(6), err)
        scale = min(1.0, 0.5 / max(np.abs(step).max(), 1e-300))  # at most 0.5 rad per iteration
        q = np.clip(q + scale * step, lower, upper)
        damping = max(damping * 0.5, 1e-9) if np.linalg.norm(err) < 1e-3 else damping
    return q, bool(np.linalg.norm(body_pose_error(chain.tip_pose(q, base), target)) < tol * 1e3)
