"""A Kalman filter that resists impulsive feature outliers (a reflection, a mislabelled dot).

Each row i of J has its own covariance P_i (n x n): an outlier in one point's coordinates must
not change how much the filter trusts the other rows. Per increment, with the innovation
nu_i = df_i - J_i dq and the prior P_i- = P_i + Q:

    scale = 1.4826 median_i |nu_i| + r          robust size of this increment's innovations, px
    huber:        w_i = 1 if |nu_i| <= c scale, else c scale / |nu_i|
    correntropy:  w_i = exp(-e_i^2 / (2 kernel^2)), e_i the row's residual after the update,
                  found by fixed-point iteration (maximum-correntropy KF)
    rows with |nu_i| > gate * scale get w_i = 0 (innovation gating)
    s_i = dq^T P_i- dq + r^2;  k_i = w_i P_i- dq / s_i;  J_i += k_i^T nu_i;  P_i = P_i- - k_i dq^T P_i-

The weight scales the gain itself (not only R: once P dominates r^2, R / w would hardly change
the gain); with 0 <= w <= 1 the covariance stays positive semi-definite. `downweighted` in the
info counts rows with 0 < w < 1/2.

An outlier moves one point, so it shows in 2 of the m rows while a stale J shows in all of them:
the median across rows tells the two apart without a tuned noise level. Process noise as in
adaptive_kalman, per radian travelled: Q = (state_noise_per_rad ||dq||)^2 I. Units: px, rad, px/rad.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field

from uvs_core.estimation import Estimator, EstimatorConfig
from uvs_core.records import Increment

from .common import shared_rows


class RobustKalmanConfig(EstimatorConfig):
    loss: Literal["huber", "correntropy"] = Field(default="huber",
                                                  description="how large innovations are down-weighted")
    huber_threshold: float = Field(default=3.0, gt=0,
                                   description="c: innovations beyond c * scale are down-weighted (huber)")
    kernel_px: float = Field(default=2.0, gt=0, description="Gaussian kernel width of the correntropy loss, px")
    gate: float = Field(default=8.0, gt=0, description="rows whose innovation exceeds gate * scale are ignored")
    measurement_noise_px: float = Field(default=0.05, gt=0, description="r: std of each feature increment's noise, px")
    state_noise_per_rad: float = Field(default=1000.0, gt=0, description="std of each entry's change per rad of joint "
                                                                         "travel, px/rad per rad")
    initial_std: float = Field(default=1.0, gt=0,
                               description="std of the initial estimate's entries, px/rad (P0 = std^2 I)")
    iterations: int = Field(default=3, ge=1, le=20, description="fixed-point iterations of the correntropy weights")


class RobustKalman(Estimator[RobustKalmanConfig]):
    """Row-wise Kalman filter with robust (Huber or maximum-correntropy) weights and innovation
    gating, for impulsive feature outliers."""

    name = "robust_kalman"

    def reset(self, J0: np.ndarray, probes: list[Increment]) -> None:
        self.P = shared_rows(self.config.initial_std**2 * np.eye(self.n), self.m)
        self.downweighted = self.gated = 0

    def covariance(self) -> np.ndarray:
        return self.P.copy()

    def diagnostics(self) -> dict:
        return {"downweighted": self.downweighted, "gated": self.gated}

    def correct(self, increment: Increment) -> bool:
        c, dq = self.config, increment.dq
        r2 = c.measurement_noise_px**2
        P_prior = self.P + c.state_noise_per_rad**2 * float(dq @ dq) * np.eye(self.n)
        P_dq = P_prior @ dq                         # (m, n)
        prior_var = P_dq @ dq                       # (m,): dq^T P_i- dq
        nu = increment.df - self.J @ dq             # (m,)
        weights = self._weights(nu, prior_var, r2)
        self.downweighted += int(np.sum((weights > 0) & (weights < 0.5)))
        self.gated += int(np.sum(weights == 0))
        k = weights[:, None] * P_dq / (prior_var + r2)[:, None]
        self.J = self.J + k * nu[:, None]
        P = P_prior - k[:, :, None] * P_dq[:, None, :]
        self.P = 0.5 * (P + np.transpose(P, (0, 2, 1)))
        return True

    def _weights(self, nu: np.ndarray, prior_var: np.ndarray, r2: float) -> np.ndarray:
        c = self.config
        scale = 1.4826 * float(np.median(np.abs(nu))) + c.measurement_noise_px
        size = np.abs(nu)
        if c.loss == "huber":
            bound = c.huber_threshold * scale
            weights = np.where(size <= bound, 1.0, bound / np.maximum(size, 1e-300))
        else:
            weights = np.ones_like(nu)
            for _ in range(c.iterations):
                residual = nu * (1 - weights * prior_var / (prior_var + r2))  # the row's residual after the update
                weights = np.maximum(np.exp(-residual**2 / (2 * c.kernel_px**2)), 1e-12)
        return np.where(size > c.gate * scale, 0.0, weights)
