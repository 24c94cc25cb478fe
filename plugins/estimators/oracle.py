"""The calibrated baseline: the simulator's true Jacobian, as if camera, kinematics and hand-eye
were all calibrated. For comparisons only (simulation): it reads the ground truth that the run
context carries in simulation, and refuses to run without it.

Built on the estimator kit with the kit's three policies replaced: no exploratory moves, J0 the
true Jacobian at the start pose, and no increment skipped (each gives the truth at its end pose).
"""

from __future__ import annotations

import numpy as np

from uvs_core.context import RunContext
from uvs_core.estimation import Estimator
from uvs_core.records import Increment
from uvs_core.stages import StageConfig


class OracleConfig(StageConfig):
    pass


class OracleJacobian(Estimator[OracleConfig]):
    """Calibrated baseline (simulation only): the true joint-image Jacobian at each increment's
    end pose; no exploratory moves."""

    name = "oracle"
    calibrated = True  # `uvs plugins` marks it: not an uncalibrated method

    @property
    def who(self) -> str:
        """How the refusal without ground truth names this estimator (its subclasses' own type)."""
        return f"estimator type {self.name!r}"

    def start_run(self, context: RunContext) -> None:
        context.require_truth(self.who)
        super().start_run(context)

    def probe_moves(self, n_joints: int) -> list[np.ndarray]:
        return []

    def initial_jacobian(self, m: int, n: int, probes: list[Increment]) -> np.ndarray:
        return np.array(self.context.require_truth(self.who).ground_truth().jacobian, dtype=float)

    def skips(self, dq: np.ndarray) -> bool:
        return False

    def correct(self, increment: Increment) -> bool:
        self.J = np.array(self.context.require_truth(self.who).true_jacobian(increment.q1), dtype=float)
        return True
