"""The calibrated baseline: the simulator's true Jacobian, as if camera, kinematics and hand-eye
were all calibrated. For comparisons only (simulation): it reads the ground truth that the run
context carries in simulation, and refuses to run without it."""

from __future__ import annotations

import numpy as np

from uvs_core.context import RunContext
from uvs_core.records import Increment, JacobianEstimate, as_vector
from uvs_core.stages import JacobianEstimator, StageConfig


class OracleConfig(StageConfig):
    pass


class OracleJacobian(JacobianEstimator[OracleConfig]):
    """Calibrated baseline (simulation only): the true joint-image Jacobian at each increment's
    end pose; no exploratory moves."""

    name = "oracle"
    calibrated = True  # `uvs plugins` marks it: not an uncalibrated method

    def start_run(self, context: RunContext) -> None:
        context.require_truth("estimator type 'oracle'")
        super().start_run(context)

    def initialize(self, m: int, n: int, probes: list[Increment]) -> JacobianEstimate:
        truth = self.context.require_truth("estimator type 'oracle'")
        return self._estimate(truth.ground_truth().jacobian, 0.0)

    def update(self, increment: Increment) -> JacobianEstimate:
        truth = self.context.require_truth("estimator type 'oracle'")
        m, n = self.J.shape
        as_vector(increment.dq, n, "oracle: dq")
        as_vector(increment.df, m, "oracle: df")
        return self._estimate(truth.true_jacobian(increment.q1), increment.t1)

    def _estimate(self, J: np.ndarray, timestamp: float) -> JacobianEstimate:
        self.J = np.array(J, dtype=float)
        return JacobianEstimate(self.J.copy(), timestamp, seq=0, updates=0)
