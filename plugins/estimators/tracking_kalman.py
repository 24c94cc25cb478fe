"""A Kalman filter of the Jacobian and the target's image velocity together (tracking a moving
target with an eye-in-hand camera, where the image moves both with the arm and with the target).

The image moves as df = J dq + d dt + v: J (m, n) px/rad, d (m,) px/s the target's image velocity
at fixed joints, v ~ N(0, R) the increment's noise. Each row i's state is theta_i = [J_i, d_i]
(n + 1,), observed through the regressor phi = [dq; dt]; every row sees the same phi, so (as in
the kalman module) one (n+1, n+1) covariance block P serves all rows:

    P- = P + Q,  Q = diag(q_J^2 I_n, q_d^2)        (random walks of J and of d, per update)
    s = phi^T P- phi + r^2;  k = P- phi / s
    theta_i += k (df_i - theta_i phi);  P = P- - k (P- phi)^T

q_d >> q_J dt-scaled: an unexplained image motion the arm did not cause goes to d first, which is
what keeps J_hat from learning the target's motion as arm motion. phi never vanishes (dt > 0), so
no increment is skipped for a small dq: d is learned with the arm at rest too. Units: J px/rad,
d px/s, dq rad, dt s, noises as standard deviations.
"""

from __future__ import annotations

import numpy as np
from pydantic import Field

from uvs_core.estimation import Estimator, EstimatorConfig
from uvs_core.records import Increment

from .common import shared_rows


class TrackingKalmanConfig(EstimatorConfig):
    measurement_noise_px: float = Field(default=0.1, gt=0, description="std of each feature increment's noise, px "
                                                                       "(r)")
    state_noise: float = Field(default=1.0, gt=0, description="std of each Jacobian entry's random walk per update, "
                                                              "px/rad (q_J)")
    target_velocity_noise_px_s: float = Field(default=20.0, gt=0,
                                              description="std of each target image velocity's random walk per "
                                                          "update, px/s (q_d): how fast the target may change speed")
    initial_std: float = Field(default=1.0, gt=0, description="std of J0's entries, px/rad")
    initial_velocity_std_px_s: float = Field(default=100.0, gt=0,
                                             description="std of the initial target image velocity (0), px/s")


def augmented_rows_step(theta: np.ndarray, P: np.ndarray, phi: np.ndarray, df: np.ndarray, Q: np.ndarray,
                        r_var: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One predict + correct of the row-shared filter on theta (m, k) with regressor phi (k,).
    Returns (theta, P, innovation df - theta phi before the correction)."""
    P_prior = P + Q
    P_phi = P_prior @ phi
    k = P_phi / (phi @ P_phi + r_var)
    innovation = df - theta @ phi
    P_post = P_prior - np.outer(k, P_phi)
    return theta + np.outer(innovation, k), 0.5 * (P_post + P_post.T), innovation


class TrackingKalman(Estimator[TrackingKalmanConfig]):
    """Kalman filter over the rows [J_i, d_i]: the Jacobian and the target's image velocity."""

    name = "tracking_kalman"

    def reset(self, J0: np.ndarray, probes: list[Increment]) -> None:
        c = self.config
        self.d = np.zeros(self.m)
        self.P = np.diag([c.initial_std**2] * self.n + [c.initial_velocity_std_px_s**2])
        self.Q = np.diag([c.state_noise**2] * self.n + [c.target_velocity_noise_px_s**2])
        self.last_innovation_px = 0.0

    def skips(self, dq: np.ndarray) -> bool:
        return False  # the regressor [dq; dt] does not vanish with dq: d is learned at rest too

    def covariance(self) -> np.ndarray:
        return shared_rows(self.P[:self.n, :self.n], self.m)

    def target_velocity(self) -> np.ndarray:
        return self.d.copy()

    def diagnostics(self) -> dict:
        return {"innovation_px": self.last_innovation_px, "target_velocity_std_px_s": float(np.sqrt(self.P[-1, -1]))}

    def correct(self, increment: Increment) -> bool:
        if increment.dt <= 0:
            return False
        theta = np.column_stack([self.J, self.d])
        phi = np.append(increment.dq, increment.dt)
        theta, self.P, innovation = augmented_rows_step(theta, self.P, phi, increment.df, self.Q,
                                                        self.config.measurement_noise_px**2)
        self.J, self.d = theta[:, :-1], theta[:, -1]
        self.last_innovation_px = float(np.sqrt(np.mean(innovation**2)))
        return True
