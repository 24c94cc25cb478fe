"""One row of steps.jsonl per control step (the format is docs/record-format.md): what the
controller saw and sent, the estimate it used, the increments the estimator took since the row
before and, in simulation, the ground truth. A row is on disk before the step counts."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..capabilities import GroundTruthSource
from ..jacobian import relative_error
from ..records import Increment, JacobianEstimate, JointState
from ..stages import Controller
from .progress import Progress
from .recorder import RunRecorder
from .servo import FeatureSample
from .session import TerminationSignals
from .task import Goal
from .timing import SectionTimer
from .truth import truth_row


@dataclass(frozen=True)
class RecordedStep:
    """What the judge needs of a recorded step."""

    step: int
    error_px: float  # NaN when the step had no measurement
    truth: dict | None


class StepRecorder:
    def __init__(self, recorder: RunRecorder, progress: Progress, controller: Controller, goal: Goal,
                 truth: GroundTruthSource | None, timer: SectionTimer):
        self.recorder, self.progress, self.controller, self.goal = recorder, progress, controller, goal
        self.truth, self.timer = truth, timer
        self.steps = 0
        self.last_row: dict = {}
        self.peak_velocity = 0.0

    def record(self, now: float, sample: FeatureSample | None, joints: JointState, sent: np.ndarray,
               zero_reason: str | None, estimate: JacobianEstimate, init_probes: list[Increment] | None,
               increments: list[Increment]) -> RecordedStep:
        """Write the step commanded at `now` (`sent` to the arm, with `estimate`)."""
        goal = self.goal
        self.peak_velocity = max(self.peak_velocity, float(np.max(np.abs(sent))))
        f = sample.features.f if sample is not None else np.full_like(goal.f_star, np.nan)
        measured = zero_reason is None or sample is not None
        error = self.controller.error_norm(f, goal.f_star) if measured else float("nan")
        row = {"step": self.steps + 1, "t": now, "q": joints.q, "q_dot": joints.q_dot, "u": sent, "f": f,
               "f_star": goal.f_star, "error_px": error,
               "valid": None if sample is None else sample.features.valid,
               "feature_age_s": None if sample is None else now - sample.features.timestamp,
               "J_hat": estimate.J, "J_hat_seq": estimate.seq, "cond_J_hat": float(np.linalg.cond(estimate.J)),
               "J_std": (None if estimate.covariance is None
                         else np.sqrt(np.diagonal(estimate.covariance, axis1=1, axis2=2))),
               "estimator_info": estimate.info, "zero_reason": zero_reason}
        if estimate.target_velocity is not None:  # only estimators of target motion add the column
            row["target_velocity_hat"] = estimate.target_velocity
        if init_probes is not None:
            row["estimator_init"] = {"probes": [increment_row(p) for p in init_probes]}
        row["increments"] = [increment_row(i) for i in increments]
        if self.truth is not None:
            with self.timer.section("truth"):
                row["truth"] = truth_row(self.truth.ground_truth(), goal.truth)
                row["truth"]["J_hat_error"] = relative_error(estimate.J, row["truth"]["J"])
        with TerminationSignals.deferred():  # a stop signal now would leave a row written but not counted
            self.recorder.step(row)
            self.steps = row["step"]
        self.last_row = row
        self.progress.update(self.steps, now, error, row.get("truth", {}).get("error_px"), zero_reason)
        return RecordedStep(self.steps, error, row.get("truth"))


def increment_row(increment: Increment) -> dict:
    """An Increment as the record keeps it (see docs/record-format.md)."""
    return {"q0": increment.q0, "q1": increment.q1, "f0": increment.f0, "f1": increment.f1,
            "t0": increment.t0, "t1": increment.t1, "after_gap": increment.after_gap}
