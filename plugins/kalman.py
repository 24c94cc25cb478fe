"""The paper's Kalman-filter estimate of the joint-image Jacobian (Algorithm 1).

State x = the rows of J stacked (m*n,), random walk x_{k+1} = x_k + w, w ~ N(0, Q). Measurement
z = df = H x + v, v ~ N(0, R), H = blockdiag(dq^T, ..., dq^T) (m blocks). Units: J in px/rad,
dq in rad, df in px; Q and R are configured as standard deviations.

With P0, Q and R all multiples of the identity (as configured here) and every row of J seeing the
same dq, the covariance stays block diagonal with m equal blocks, P = I_m (x) P_row, and S is a
scalar times I_m. The filter therefore keeps one n x n block and updates all rows with one gain
vector: the same numbers as the 48-state form (tests/test_kalman.py checks it against that form)
at a fraction of the cost, which matters inside a 50 Hz control period.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field

from uvs_core import hookimpl
from uvs_core.records import JacobianEstimate, as_vector
from uvs_core.stages import JacobianEstimator, StageConfig


class KalmanJacobian(JacobianEstimator):
    """Kalman filter over the stacked rows of J (Peng & Wu 2020, Algorithm 1)."""

    name = "kalman"

    class Config(StageConfig):
        measurement_noise_px: float = Field(0.1, gt=0, description="std of each feature increment's noise, px (R = std^2 I)")
        state_noise: float = Field(1.0, gt=0, description="std of each Jacobian entry's random walk per update, px/rad (Q = std^2 I)")
        initial_std: float = Field(1.0, gt=0, description="std of the initial estimate's entries, px/rad (P0 = std^2 I)")
        init: Literal["identity", "explore"] = Field("explore", description="identity: J0 = I (m x n); explore: J0 from one small move per joint")
        explore_step_rad: float = Field(0.01, gt=0, le=0.2, description="amplitude of each exploratory joint move, rad")
        min_dq_rad: float = Field(2e-4, ge=0, description="skip updates whose ||dq|| is below this: the feature change would be mostly noise")

    def __init__(self, config: Config | None = None):
        super().__init__(config)
        self.x = np.zeros(0)
        self.P_row = np.zeros((0, 0))  # the covariance block each row of J shares (n, n)
        self.m = self.n = 0
        self.updates = self.skipped = 0

    def probe_moves(self, n_joints: int) -> list[np.ndarray]:
        if self.config.init == "identity":
            return []
        return [self.config.explore_step_rad * np.eye(n_joints)[i] for i in range(n_joints)]

    def initialize(self, m: int, n: int, probes: list[tuple[np.ndarray, np.ndarray]]) -> JacobianEstimate:
        # J0 first: insufficient probes raise ValueError and leave the current estimate intact.
        J0 = np.eye(m, n) if self.config.init == "identity" else jacobian_from_probes(m, n, probes)
        self.m, self.n = m, n
        self.x = J0.reshape(-1).copy()
        self.P_row = self.config.initial_std**2 * np.eye(n)
        self.updates = self.skipped = 0
        return JacobianEstimate(J0, timestamp=0.0, seq=0, updates=0)

    @property
    def J(self) -> np.ndarray:
        return self.x.reshape(self.m, self.n)

    @property
    def P(self) -> np.ndarray:
        """The full state covariance (m*n, m*n), as in the paper: I_m (x) P_row."""
        return np.kron(np.eye(self.m), self.P_row)

    def update(self, dq: np.ndarray, df: np.ndarray, timestamp: float) -> JacobianEstimate:
        dq = as_vector(dq, self.n, "kalman: dq")
        df = as_vector(df, self.m, "kalman: df")
        if np.linalg.norm(dq) < self.config.min_dq_rad:
            # No predict either: while the arm is (nearly) still, P would grow by Q each period
            # and the next tiny, noise-dominated increment would then be trusted fully.
            self.skipped += 1
        else:
            self._kalman_step(dq, df)
            self.updates += 1
        return JacobianEstimate(self.J.copy(), timestamp=timestamp, seq=self.updates + self.skipped, updates=self.updates)

    def _kalman_step(self, dq: np.ndarray, df: np.ndarray) -> None:
        # Per row i of J (all rows share P_row, see the module docstring):
        #   P- = P + Q;  s = dq^T P- dq + r^2;  k = P- dq / s
        #   J_i += k^T (df_i - J_i dq);  P = (I - k dq^T) P-
        P_prior = self.P_row + self.config.state_noise**2 * np.eye(self.n)
        P_dq = P_prior @ dq
        k = P_dq / (dq @ P_dq + self.config.measurement_noise_px**2)
        J = self.J
        J = J + np.outer(df - J @ dq, k)
        P_row = P_prior - np.outer(k, P_dq)
        if not (np.all(np.isfinite(J)) and np.all(np.isfinite(P_row))):
            raise FloatingPointError(f"kalman: update with dq={dq.tolist()} made the estimate non-finite")
        self.x, self.P_row = J.reshape(-1), 0.5 * (P_row + P_row.T)  # symmetrise: round-off would accumulate


def jacobian_from_probes(m: int, n: int, probes: list[tuple[np.ndarray, np.ndarray]]) -> np.ndarray:
    """Least-squares J0 with J0 dq_k ~= df_k over the probes; every joint must have been moved."""
    if not probes:
        raise ValueError("kalman: init 'explore' needs exploratory moves, none were executed")
    DQ = np.column_stack([as_vector(dq, n, "kalman: probe dq") for dq, _ in probes])
    DF = np.column_stack([as_vector(df, m, "kalman: probe df") for _, df in probes])
    if np.linalg.matrix_rank(DQ, tol=1e-9) < n:
        raise ValueError(f"kalman: the {len(probes)} exploratory moves do not move all {n} joints")
    return DF @ np.linalg.pinv(DQ)


@hookimpl
def uvs_register_stages(register):
    register(KalmanJacobian)
