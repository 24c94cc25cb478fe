"""What both schedules do at each estimator and controller tick, independent of threading."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..records import Features, JointState
from ..stages import Controller, JacobianEstimator


@dataclass(frozen=True)
class FeatureSample:
    """Features with the joint state at the moment their frame was captured."""

    features: Features
    joints: JointState


class IncrementTracker:
    """Feeds the estimator (dq, df) between consecutive valid feature samples. A lost sample breaks
    the chain: the next increment starts from the next valid sample, never across the gap."""

    def __init__(self, estimator: JacobianEstimator):
        self.estimator = estimator
        self.previous: FeatureSample | None = None

    def offer(self, sample: FeatureSample | None, timestamp: float):
        """Update with `sample` if it is new; return the new JacobianEstimate or None."""
        if sample is None or sample is self.previous:
            return None
        if not sample.features.all_valid:
            self.previous = None
            return None
        previous, self.previous = self.previous, sample
        if previous is None:
            return None
        dq = sample.joints.q - previous.joints.q
        df = sample.features.f - previous.features.f
        return self.estimator.update(dq, df, timestamp)


def control_command(controller: Controller, sample: FeatureSample | None, f_star: np.ndarray, J_hat: np.ndarray,
                    joints: JointState, limits: np.ndarray, now: float, max_age_s: float,
                    compensate_latency: bool = False) -> tuple[np.ndarray, str | None]:
    """The command to send and, when it is zero for safety, why.

    compensate_latency: give the controller the features moved on to the present by the joint
    motion since their frame was captured, f + J_hat (q_now - q_capture), instead of f as seen.
    A frame's age then stops acting as a delay inside the loop (which is what destabilises a
    proportional law on a slow camera); J_hat's error only scales the correction, which is small.
    """
    zero = np.zeros_like(limits)
    if sample is None:
        return zero, "no features yet"
    if not sample.features.all_valid:
        return zero, f"features lost: {sample.features.lost_reason}"
    age = now - sample.features.timestamp
    if age > max_age_s:
        return zero, f"features stale: {age * 1000:.0f} ms old (limit {max_age_s * 1000:.0f} ms)"
    f = sample.features.f
    if compensate_latency:
        f = f + J_hat @ (joints.q - sample.joints.q)
    u = controller.command(f, f_star, J_hat, joints, limits)
    if u.shape != zero.shape or not np.all(np.isfinite(u)):
        return zero, f"controller {controller.name!r} gave a non-finite or mis-shaped command {np.asarray(u).tolist()}"
    return u, None
