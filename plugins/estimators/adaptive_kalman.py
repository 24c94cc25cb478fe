"""A Kalman filter whose process noise follows the innovations (adaptive KF).

The true Jacobian changes with the joints, not with time: the random walk is modelled per radian
travelled, Q_k = (sigma_k ||dq_k||)^2 I, sigma in px/rad per rad. sigma_k is estimated online
from the innovations nu = df - J dq (m,), whose expected mean square is

    E[mean(nu^2)] = dq^T P dq + sigma^2 ||dq||^4 + r^2

so each increment gives a sample of sigma^2, (mean(nu^2) - dq^T P dq - r^2) / ||dq||^4, and

    sage_husa:  sigma_k^2 = (1 - d_k) sigma_{k-1}^2 + d_k * sample,  d_k = (1 - b) / (1 - b^(k+1))
                (Sage-Husa's fading estimator with forgetting b, clipped to [min, max]: Q stays
                positive definite)
    fading:     sigma fixed at state_noise_per_rad, and the prior inflated instead,
                P- = phi P + Q with phi = max(1, mean(nu^2) / (dq^T P dq + Q-term + r^2))
                (a fading-memory / strong-tracking filter)

The predict uses sigma_{k-1}; the correction is the row-shared Kalman step of the kalman module
(rows share one n x n covariance block). Units: J px/rad, dq rad, df px, r px.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field

from uvs_core.estimation import Estimator, EstimatorConfig
from uvs_core.records import Increment

from .common import shared_rows
from .kalman import kalman_rows_step


class AdaptiveKalmanConfig(EstimatorConfig):
    method: Literal["sage_husa", "fading"] = Field(default="sage_husa",
                                                   description="how the innovations adapt the filter "
                                                               "(module docstring)")
    measurement_noise_px: float = Field(default=0.05, gt=0, description="r: std of each feature increment's noise, px")
    state_noise_per_rad: float = Field(default=1000.0, gt=0,
                                       description="sigma_0: initial std of each entry's change per "
                                                   "rad of joint travel, px/rad per rad")
    min_state_noise_per_rad: float = Field(default=50.0, gt=0, description="lower clip of sigma, px/rad per rad")
    max_state_noise_per_rad: float = Field(default=20000.0, gt=0, description="upper clip of sigma, px/rad per rad")
    forgetting: float = Field(default=0.95, gt=0, lt=1, description="b: Sage-Husa forgetting factor (0.95-0.99)")
    initial_std: float = Field(default=1.0, gt=0,
                               description="std of the initial estimate's entries, px/rad (P0 = std^2 I)")


class AdaptiveKalman(Estimator[AdaptiveKalmanConfig]):
    """Kalman filter with per-radian process noise adapted from the innovations (Sage-Husa or
    fading memory)."""

    name = "adaptive_kalman"

    def reset(self, J0: np.ndarray, probes: list[Increment]) -> None:
        self.P_row = self.config.initial_std**2 * np.eye(self.n)
        self.sigma2 = self.config.state_noise_per_rad**2
        self.phi = 1.0
        self.k = 0

    def covariance(self) -> np.ndarray:
        return shared_rows(self.P_row, self.m)

    def diagnostics(self) -> dict:
        return {"state_noise_per_rad": float(np.sqrt(self.sigma2)), "fading": self.phi}

    def correct(self, increment: Increment) -> bool:
        c, dq, df = self.config, increment.dq, increment.df
        r2, travel2 = c.measurement_noise_px**2, float(dq @ dq)
        innovation = df - self.J @ dq
        mean_square = float(np.mean(innovation**2))
        P = self.P_row
        if c.method == "fading":
            predicted = dq @ P @ dq + self.sigma2 * travel2**2 + r2
            self.phi = max(1.0, mean_square / predicted)
            P = self.phi * P
        self.J, self.P_row, _ = kalman_rows_step(self.J, P, dq, df, self.sigma2 * travel2, r2)
        if c.method == "sage_husa":
            self.k += 1
            d = (1 - c.forgetting) / (1 - c.forgetting ** (self.k + 1))
            sample = (mean_square - dq @ P @ dq - r2) / travel2**2
            sigma2 = (1 - d) * self.sigma2 + d * sample
            self.sigma2 = float(np.clip(sigma2, c.min_state_noise_per_rad**2, c.max_state_noise_per_rad**2))
        return True
