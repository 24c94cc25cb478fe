"""The calibrated baseline of a tracking task: the oracle's true Jacobian, and the true image
velocity of the target from the simulator's ground truth (zero for a target that does not move).
For comparisons only (simulation)."""

from __future__ import annotations

import numpy as np

from .oracle import OracleJacobian


class TrackingOracle(OracleJacobian):
    """Calibrated baseline for moving targets (simulation only): the true Jacobian and the true
    image velocity of the target; no exploratory moves."""

    name = "tracking_oracle"

    def target_velocity(self) -> np.ndarray:
        if self.m == 0:
            return np.zeros(self.m)
        truth = self.context.require_truth(self.who).ground_truth()
        velocity = truth.extra.get("target_image_velocity_px_s")
        return np.zeros(self.m) if velocity is None else np.array(velocity, dtype=float)
