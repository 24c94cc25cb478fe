"""Intermediate image goals for a large rotation about the optical axis (task.path).

The plain image-based law moves every point on a straight line to its goal; for a rotation of
180 deg about the optical axis those lines pass through the centroid, and the law asks the
camera to back away along its axis instead of turning (Chaumette's conundrum). Planned in the
image alone, from the first image f0 and the goal f* (no calibration):

    z_i = u_i + j v_i,  c0, c* the centroids,  a = sum conj(z0_i - c0)(z*_i - c*) / sum |z0_i - c0|^2
    a = s e^{j theta}: the similarity (rotation theta, scale s) that best maps f0 onto f* about
    the centroids; r_i = (z*_i - c*) - a (z0_i - c0) what it leaves unexplained.

    goal k of n (tau = k / n, n = ceil(|theta| / max_rotation)):
    z_i(tau) = c0 + tau (c* - c0) + s^tau e^{j tau theta} (z0_i - c0) + tau r_i

Each goal is a rotation of at most max_rotation from the one before, which the plain law
reaches turning, not retreating; the law servos to goal k until its error is below switch_px,
then to the next; the last goal is f* itself. J* (probed at f*) is the Jacobian of the last goal
only: toward an intermediate one the law gets J_hat in its place. Failure cases (docs/limits.md): theta is
ambiguous at exactly 180 deg (either way is taken, the joint limits are not known here); a
path whose intermediate poses leave the image or the arm's range is not detected in advance.
"""

from __future__ import annotations

import math

import numpy as np

from ..config.model import ImagePathConfig


def _complex(f: np.ndarray) -> np.ndarray:
    points = np.asarray(f, float).reshape(-1, 2)
    return points[:, 0] + 1j * points[:, 1]


def _flat(z: np.ndarray) -> np.ndarray:
    return np.column_stack([np.real(z), np.imag(z)]).ravel()


def similarity(f0: np.ndarray, f1: np.ndarray) -> tuple[float, float]:
    """(rotation rad, scale) of the similarity about the centroids that best maps f0 onto f1."""
    z0, z1 = _complex(f0), _complex(f1)
    d0, d1 = z0 - z0.mean(), z1 - z1.mean()
    a = np.sum(np.conj(d0) * d1) / np.sum(np.abs(d0) ** 2)
    return float(np.angle(a)), float(np.abs(a))


class ImagePath:
    """The goals (n, m) px from f0 to f_star; `goal_for(f)` is the one to servo to now."""

    def __init__(self, f0: np.ndarray, f_star: np.ndarray, config: ImagePathConfig):
        z0, z1 = _complex(f0), _complex(f_star)
        c0, c1 = z0.mean(), z1.mean()
        theta, scale = similarity(f0, f_star)
        a = scale * np.exp(1j * theta)
        residual = (z1 - c1) - a * (z0 - c0)
        n = max(1, math.ceil(abs(theta) / math.radians(config.max_rotation_deg) - 1e-9))
        goals = []
        for k in range(1, n):
            tau = k / n
            z = c0 + tau * (c1 - c0) + scale ** tau * np.exp(1j * tau * theta) * (z0 - c0) + tau * residual
            goals.append(_flat(z))
        goals.append(np.asarray(f_star, float).copy())
        self.goals = np.array(goals)
        self.rotation_rad, self.scale = theta, scale
        self.switch_px = config.switch_px
        self.index = 0

    @property
    def at_last(self) -> bool:
        """Whether the goal now is f* itself."""
        return self.index == len(self.goals) - 1

    def goal_for(self, f: np.ndarray) -> np.ndarray:
        """The goal to servo to at features f (m,): the next one once f is within switch_px of this."""
        while self.index < len(self.goals) - 1 and np.linalg.norm(f - self.goals[self.index]) < self.switch_px:
            self.index += 1
        return self.goals[self.index]
