"""The paper's proportional law (Algorithm 2): u = lambda * pinv(J_hat) * (f* - f), clamped."""

from __future__ import annotations

import numpy as np
from pydantic import Field

from uvs_core import hookimpl
from uvs_core.records import JointState, clamp_preserving_direction
from uvs_core.stages import Controller, StageConfig


def pinv_apply(J: np.ndarray, e: np.ndarray, rcond: float) -> np.ndarray:
    """pinv(J, rcond) @ e from one thin SVD, without forming pinv(J) (half np.linalg.pinv's time
    on 8 x 6; this runs every control period). Singular values <= rcond * the largest count as 0,
    as in numpy's pinv."""
    U, s, Vt = np.linalg.svd(J, full_matrices=False)
    keep = s > rcond * s[0]
    return Vt[keep].T @ ((U[:, keep].T @ e) / s[keep])


class Proportional(Controller):
    """u = gain * pinv(J_hat, rcond) * (f* - f), then a direction-preserving clamp."""

    name = "proportional"

    class Config(StageConfig):
        gain: float = Field(0.5, gt=0, description="lambda, 1/s: the feature error decays about as exp(-gain t)")
        rcond: float = Field(1e-3, gt=0, lt=1, description="singular values of J_hat below rcond * the largest are ignored in the pseudo-inverse")
        max_joint_velocity_rad_s: float | None = Field(None, gt=0, description="extra clamp below the arm's own limits, rad/s")

    def command(self, f: np.ndarray, f_star: np.ndarray, J_hat: np.ndarray,
                joints: JointState, velocity_limits: np.ndarray) -> np.ndarray:
        error = np.asarray(f_star, float) - np.asarray(f, float)
        u = self.config.gain * pinv_apply(J_hat, error, self.config.rcond)
        limits = np.asarray(velocity_limits, float)
        if self.config.max_joint_velocity_rad_s is not None:
            limits = np.minimum(limits, self.config.max_joint_velocity_rad_s)
        return clamp_preserving_direction(u, limits)


@hookimpl
def uvs_register_stages(register):
    register(Proportional)
