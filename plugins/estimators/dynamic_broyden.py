"""Dynamic Broyden (Piepmeier, McMurray & Lipkin, IEEE T-RA 2004) with the target's image velocity
estimated beside J, for an eye-in-hand camera that cannot see the target's motion apart from its own.

The image moves as df = J dq + d dt (d, px/s: the target's image velocity at fixed joints).
Piepmeier's update removes the target's part from the secant condition,

    J += alpha (df - J dq - d dt) dq^T / (dq^T dq);

here d is not observed, so both are updated from the one residual r = df - J dq - d dt as one
Broyden step on theta = [J, d] with regressor phi = [dq; dt] in the metric S = diag(I_n, w^2):

    J += alpha r dq^T / (dq^T dq + w^2 dt^2)
    d += alpha r w^2 dt / (dq^T dq + w^2 dt^2)

w (rad/s) says how the residual is split: an arm moving slower than w rad/s leaves it mostly to
d, a faster one mostly to J. The denominator never vanishes (dt > 0), so no increment is skipped
for a small dq; an update that makes cond(J) exceed max_condition is reverted, as in broyden.
"""

from __future__ import annotations

import numpy as np
from pydantic import Field

from uvs_core.estimation import Estimator, EstimatorConfig
from uvs_core.records import Increment


class DynamicBroydenConfig(EstimatorConfig):
    alpha: float = Field(default=0.5, gt=0, le=1, description="update gain (1: the new [J, d] reproduces df)")
    velocity_weight_rad_s: float = Field(default=0.1, gt=0,
                                         description="w: joint speed at which the residual is split half to J, "
                                                     "half to the target's image velocity, rad/s")
    max_condition: float | None = Field(default=1e4, gt=1,
                                        description="revert an update that makes cond(J) exceed this (null: never)")


class DynamicBroyden(Estimator[DynamicBroydenConfig]):
    """Broyden's update with the target's image velocity estimated beside J (dynamic Broyden)."""

    name = "dynamic_broyden"

    def reset(self, J0: np.ndarray, probes: list[Increment]) -> None:
        self.d = np.zeros(self.m)
        self.reverted = 0

    def skips(self, dq: np.ndarray) -> bool:
        return False  # the metric's w^2 dt^2 keeps the step bounded as dq -> 0

    def target_velocity(self) -> np.ndarray:
        return self.d.copy()

    def diagnostics(self) -> dict:
        return {"reverted": self.reverted}

    def correct(self, increment: Increment) -> bool:
        c, dq, dt = self.config, increment.dq, increment.dt
        if dt <= 0:
            return False
        w2 = c.velocity_weight_rad_s**2
        residual = increment.df - self.J @ dq - self.d * dt
        scale = c.alpha / (dq @ dq + w2 * dt * dt)
        candidate = self.J + scale * np.outer(residual, dq)
        self.d = self.d + scale * w2 * dt * residual
        if c.max_condition is not None and np.linalg.cond(candidate) > c.max_condition:
            self.reverted += 1
            return True  # d changed all the same
        self.J = candidate
        return True
