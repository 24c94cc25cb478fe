"""The paper's Kalman-filter estimate of the joint-image Jacobian (Algorithm 1).

State x = the rows of J stacked (m*n,), random walk x_{k+1} = x_k + w, w ~ N(0, Q). Measurement
z = df = H x + v, v ~ N(0, R), H = blockdiag(dq^T, ..., dq^T) (m blocks). Units: J in px/rad,
dq in rad, df in px; Q and R are configured as standard deviations.

With P0, Q and R all multiples of the identity (as configured here) and every row of J seeing the
same dq, the covariance stays block diagonal with m equal blocks, P = I_m (x) P_row, and S is a
scalar times I_m. The filter therefore keeps one n x n block and updates all rows with one gain
vector: the same numbers as the 48-state form (tests/test_kalman.py checks it against that form)
at a fraction of the cost, which matters inside a 50 Hz control period.

Increments with ||dq|| < min_dq_rad are skipped, predict included: while the arm is (nearly)
still, P would grow by Q each period and the next tiny, noise-dominated increment would then be
trusted fully.
"""

from __future__ import annotations

from typing import TypeVar

import numpy as np
from pydantic import Field

from uvs_core.estimation import Estimator, EstimatorConfig
from uvs_core.records import Increment

from .common import shared_rows


class KalmanConfig(EstimatorConfig):
    measurement_noise_px: float = Field(default=0.1, gt=0, description="std of each feature increment's noise, px "
                                                                       "(R = std^2 I)")
    state_noise: float = Field(default=1.0, gt=0,
                               description="std of each Jacobian entry's random walk per update, px/rad "
                                           "(Q = std^2 I)")
    initial_std: float = Field(default=1.0, gt=0,
                               description="std of the initial estimate's entries, px/rad (P0 = std^2 I)")


KalmanT = TypeVar("KalmanT", bound=KalmanConfig)  # generic: KalmanJacobian[MoreOptions] extends it


class KalmanJacobian(Estimator[KalmanT]):
    """Kalman filter over the stacked rows of J (Peng & Wu 2020, Algorithm 1)."""

    name = "kalman"

    def reset(self, J0: np.ndarray, probes: list[Increment]) -> None:
        self.P_row = self.config.initial_std**2 * np.eye(self.n)  # the covariance block every row shares (n, n)
        self.last_innovation_px = 0.0

    @property
    def x(self) -> np.ndarray:
        """The paper's state: the rows of J stacked, shape (m*n,)."""
        return self.J.reshape(-1)

    @property
    def P(self) -> np.ndarray:
        """The full state covariance (m*n, m*n), as in the paper: I_m (x) P_row."""
        return np.kron(np.eye(self.m), self.P_row)

    def covariance(self) -> np.ndarray:
        return shared_rows(self.P_row, self.m)

    def diagnostics(self) -> dict:
        return {"innovation_px": self.last_innovation_px}

    def correct(self, increment: Increment) -> bool:
        self.J, self.P_row, innovation = kalman_rows_step(
            self.J, self.P_row, increment.dq, increment.df, self.config.state_noise**2,
            self.config.measurement_noise_px**2)
        self.last_innovation_px = float(np.sqrt(np.mean(innovation**2)))
        return True


def kalman_rows_step(J: np.ndarray, P_row: np.ndarray, dq: np.ndarray, df: np.ndarray, q_var: float, r_var: float):
    """One predict + correct of the row-shared filter. Per row i of J (all share P_row):
        P- = P + q I;  s = dq^T P- dq + r;  k = P- dq / s;  J_i += k^T (df_i - J_i dq);  P = P- - k (P- dq)^T
    Returns (J, P_row, innovation df - J dq before the correction)."""
    P_prior = P_row + q_var * np.eye(P_row.shape[0])
    P_dq = P_prior @ dq
    k = P_dq / (dq @ P_dq + r_var)
    innovation = df - J @ dq
    P_post = P_prior - np.outer(k, P_dq)
    return J + np.outer(innovation, k), 0.5 * (P_post + P_post.T), innovation  # symmetrised: round-off accumulates
