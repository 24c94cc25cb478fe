"""What every built-in estimator shares: the initial estimate from exploratory moves, the guard
against increments too small to learn from, shape and finiteness checks, and the estimate
record with its diagnostics.

A subclass implements `_start(J0, probes)` (reset its own state) and `_correct(increment)`
(update self.J from one increment that passed the guard), and may override `covariance()` and
`_info()`. An update that makes J or the covariance non-finite is undone, state and all, and
raises FloatingPointError.
"""

from __future__ import annotations

import collections
import copy
from typing import Literal, TypeVar

import numpy as np
from pydantic import Field

from uvs_core.jacobian import least_squares_jacobian
from uvs_core.records import Increment, JacobianEstimate, as_vector
from uvs_core.stages import JacobianEstimator, StageConfig


class ProbedConfig(StageConfig):
    """Options of the initial estimate and the small-move guard (every built-in estimator has them)."""

    init: Literal["identity", "explore"] = Field(default="explore", description="identity: J0 = I (m x n); explore: J0 "
                                                                                "from one small move per joint")
    explore_step_rad: float = Field(default=0.01, gt=0, le=0.2,
                                    description="amplitude of each exploratory joint move, rad")
    min_dq_rad: float = Field(default=2e-4, gt=0,
                              description="skip increments whose ||dq|| is below this, rad: the feature "
                                          "change would be mostly noise (and dq = 0 carries no information at all)")


ProbedT = TypeVar("ProbedT", bound=ProbedConfig)


class ProbedEstimator(JacobianEstimator[ProbedT]):
    """Base of the built-in estimators (not registered itself)."""

    def __init__(self, config: ProbedT | None = None):
        super().__init__(config)
        self.J = np.zeros((0, 0))
        self.m = self.n = 0
        self.updates = self.skipped = 0
        self.timestamp = 0.0

    def probe_moves(self, n_joints: int) -> list[np.ndarray]:
        if self.config.init == "identity":
            return []
        return [self.config.explore_step_rad * np.eye(n_joints)[i] for i in range(n_joints)]

    def initialize(self, m: int, n: int, probes: list[Increment]) -> JacobianEstimate:
        # J0 first: insufficient probes raise ValueError and leave the current estimate intact.
        J0 = np.eye(m, n) if self.config.init == "identity" else least_squares_jacobian(m, n, probes, self.name)
        self.m, self.n = m, n
        self.J = J0.copy()
        self.updates = self.skipped = 0
        self.timestamp = max((probe.t1 for probe in probes), default=0.0)
        self._start(J0, probes)
        return self.estimate()

    def update(self, increment: Increment) -> JacobianEstimate:
        dq = as_vector(increment.dq, self.n, f"{self.name}: dq")
        as_vector(increment.df, self.m, f"{self.name}: df")
        self.timestamp = increment.t1
        if np.linalg.norm(dq) < self.config.min_dq_rad:
            self.skipped += 1  # nothing else either: see the kalman module on why no predict
        else:
            before = self._state()
            try:
                changed = self._correct(increment)
                covariance = self.covariance()
                finite = bool(np.all(np.isfinite(self.J)) and (covariance is None or np.all(np.isfinite(covariance))))
            except (FloatingPointError, np.linalg.LinAlgError):
                finite = False
            if not finite:
                vars(self).update(before)  # all of it: a covariance left non-finite would poison every later update
                raise FloatingPointError(f"{self.name}: the increment with dq={dq.tolist()} "
                                         "made the estimate non-finite")
            self.updates += changed is not False
        return self.estimate()

    def _state(self) -> dict:
        """A copy of everything the estimator learned (not its config or run context): arrays and
        containers copied, their elements (increments, numbers) are immutable. Cheap, as it runs
        on every update."""
        return {key: value.copy() if isinstance(value, np.ndarray) else copy.copy(value)
                if isinstance(value, (list, dict, set, collections.deque)) else value
                for key, value in vars(self).items() if key not in ("config", "context")}

    def estimate(self) -> JacobianEstimate:
        return JacobianEstimate(self.J.copy(), timestamp=self.timestamp, seq=self.updates + self.skipped,
                                updates=self.updates, covariance=self.covariance(),
                                info={"skipped": self.skipped, **self._info()})

    def covariance(self) -> np.ndarray | None:
        """Per-row covariance (m, n, n), (px/rad)^2, or None."""
        return None

    def _info(self) -> dict:
        return {}

    def _start(self, J0: np.ndarray, probes: list[Increment]) -> None:
        """Reset the estimator's own state for a new estimate J0 (self.J is already J0)."""

    def _correct(self, increment: Increment) -> bool | None:
        """Update self.J (and the estimator's own state) from one increment; return False when
        the estimator decided to keep the estimate as it was (it then does not count in updates)."""
        raise NotImplementedError


def shared_rows(P_row: np.ndarray, m: int) -> np.ndarray:
    """The per-row covariance (m, n, n) of a filter whose rows all share one block P_row (n, n)."""
    return np.broadcast_to(P_row, (m, *P_row.shape)).copy()
