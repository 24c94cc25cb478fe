"""The outlier gate: a point that jumps far from where the joint motion since the last valid
sample puts it is a feature outlier (a reflection, a mislabelled blob, a glitch), not motion.
The gate marks it invalid for that frame, so the controller commands zero for one step instead
of acting on it, and the estimator's chain breaks instead of learning from it.

    predicted_i = f_prev_i + (J_hat (q - q_prev))_i         per point i
    outlier if ||f_i - predicted_i|| > gate_px + motion_ratio * ||predicted_i - f_prev_i||

The motion term allows for J_hat's own error, which scales with the motion. Outliers are
impulsive: a point that is still "off" after MAX_REJECTED frames in a row is where it really is
(the prediction was wrong), and the gate accepts it and predicts from there. Off by default (the
paper has no gate); schedule.outlier_gate_px turns it on.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..records import JacobianEstimate
from .servo import FeatureSample

MAX_REJECTED = 2  # frames in a row; then the sample is accepted


class OutlierGate:
    def __init__(self, gate_px: float, motion_ratio: float):
        self.gate_px, self.motion_ratio = gate_px, motion_ratio
        self.previous: FeatureSample | None = None
        self.rejected = 0  # frames gated in the run
        self._in_a_row = 0

    def check(self, sample: FeatureSample, estimate: JacobianEstimate | None) -> FeatureSample:
        """`sample`, or a copy with its outlier points marked invalid."""
        features = sample.features
        if not features.all_valid:
            return sample
        previous, self.previous = self.previous, sample
        if previous is None or estimate is None:
            return sample
        moved = (estimate.J @ (sample.joints.q - previous.joints.q)).reshape(-1, 2)
        residual = np.linalg.norm(features.points - previous.features.points - moved, axis=1)
        limit = self.gate_px + self.motion_ratio * np.linalg.norm(moved, axis=1)
        outliers = residual > limit
        if not outliers.any() or self._in_a_row >= MAX_REJECTED:
            self._in_a_row = 0
            return sample
        self.previous = previous  # predict the next frame from the last trusted one
        self.rejected += 1
        self._in_a_row += 1
        worst = int(np.argmax(residual - limit))
        reason = (f"point {worst + 1} jumped {residual[worst]:.1f} px from where the joint motion puts it "
                  f"(outlier gate {limit[worst]:.1f} px)")
        gated = dataclasses.replace(features, valid=features.valid & ~outliers, lost_reason=reason)
        return dataclasses.replace(sample, features=gated)

    def reset(self) -> None:
        """Forget the last sample (after a pause: the arm may have moved meanwhile)."""
        self.previous = None
        self._in_a_row = 0
