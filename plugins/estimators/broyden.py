"""Broyden's rank-one update (Jagersand 1997), guarded.

    J += alpha (df - J dq) dq^T / (dq^T dq)

Units: J px/rad, dq rad, df px; alpha is dimensionless. The raw update divides by ||dq||^2 and
blows up near the goal, where dq -> 0 and df is mostly noise: increments below min_dq_rad are
skipped (public UVS code uses 1e-3 rad). Two optional guards more: a trust region caps the
change of one update at max_change_ratio * ||J||_F, and an update that would push cond(J) above
max_condition is reverted (as the ualberta UVS code does).
"""

from __future__ import annotations

import numpy as np
from pydantic import Field

from uvs_core.estimation import Estimator, EstimatorConfig
from uvs_core.records import Increment


class BroydenConfig(EstimatorConfig):
    alpha: float = Field(default=0.5, gt=0, le=1,
                         description="update gain (1: the new J reproduces df exactly along dq)")
    max_change_ratio: float | None = Field(default=0.2, gt=0,
                                           description="trust region: one update changes J by at most "
                                                       "this times ||J||_F (null: no cap)")
    max_condition: float | None = Field(default=1e4, gt=1,
                                        description="revert an update that makes cond(J) larger than "
                                                    "this (null: never)")


class Broyden(Estimator[BroydenConfig]):
    """Broyden's rank-one Jacobian update with a small-move guard, a trust region and a
    condition-number revert."""

    name = "broyden"

    def reset(self, J0: np.ndarray, probes: list[Increment]) -> None:
        self.reverted = self.capped = 0

    def diagnostics(self) -> dict:
        return {"reverted": self.reverted, "capped": self.capped}

    def correct(self, increment: Increment) -> bool:
        c, dq = self.config, increment.dq
        change = c.alpha * np.outer(increment.df - self.J @ dq, dq) / (dq @ dq)
        if not np.all(np.isfinite(change)):
            raise FloatingPointError("the update overflowed")  # the base undoes it and reports
        if c.max_change_ratio is not None:
            limit = c.max_change_ratio * np.linalg.norm(self.J)
            size = np.linalg.norm(change)
            if size > limit > 0:
                change *= limit / size
                self.capped += 1
        candidate = self.J + change
        if c.max_condition is not None and np.linalg.cond(candidate) > c.max_condition:
            self.reverted += 1
            return False
        self.J = candidate
        return True
