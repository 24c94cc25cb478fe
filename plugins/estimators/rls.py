"""Exponentially weighted recursive least squares (Hosoda & Asada 1994), with its covariance
kept from winding up.

Per row i of J (all rows share the information matrix A, n x n, rad^2):

    A = rho A + dq dq^T            (exponential forgetting), or
    A = A - (1 - rho) A dq dq^T A / (dq^T A dq) + dq dq^T
                                   (directional forgetting, Kulhavy: only the information along
                                    the direction being measured again is discounted)
    k = A^-1 dq;  J_i += (df_i - J_i dq) k^T

With exponential forgetting, directions the motion no longer excites lose information until A
is singular (wind-up: the next small move there is trusted blindly); `bounded` keeps every
eigenvalue of A^-1 at most max_covariance. The initial A is the probes' information plus
initial_information * I. The reported covariance is measurement_noise_px^2 A^-1 per row.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field

from uvs_core.estimation import Estimator, EstimatorConfig
from uvs_core.records import Increment

from .common import shared_rows


class RlsConfig(EstimatorConfig):
    forgetting: float = Field(default=0.95, gt=0, le=1,
                              description="rho: weight of the past per increment (1: ordinary "
                                          "least squares, 0.9: memory of ~10 increments)")
    mode: Literal["bounded", "directional"] = Field(default="bounded",
                                                    description="bounded: exponential forgetting with the "
                                                                "covariance capped; directional: forget only along dq")
    max_covariance: float = Field(default=1e6, gt=0,
                                  description="bounded mode: the largest eigenvalue allowed for A^-1, "
                                              "rad^-2")
    initial_information: float = Field(default=1e-6, gt=0,
                                       description="added to the probes' information dq dq^T at the "
                                                   "start (times I), rad^2")
    measurement_noise_px: float = Field(default=0.1, gt=0,
                                        description="nominal std of a feature increment, px: scales the "
                                                    "reported covariance only")


class RecursiveLeastSquares(Estimator[RlsConfig]):
    """Exponentially weighted RLS with bounded covariance or directional forgetting."""

    name = "rls"

    def reset(self, J0: np.ndarray, probes: list[Increment]) -> None:
        self.A = self.config.initial_information * np.eye(self.n)
        for probe in probes:
            self.A += np.outer(probe.dq, probe.dq)

    def covariance(self) -> np.ndarray:
        return shared_rows(self.config.measurement_noise_px**2 * np.linalg.inv(self.A), self.m)

    def diagnostics(self) -> dict:
        return {"information_min": float(np.linalg.eigvalsh(self.A)[0])}

    def correct(self, increment: Increment) -> bool:
        c, dq = self.config, increment.dq
        if c.mode == "directional":
            A_dq = self.A @ dq
            A = self.A - (1 - c.forgetting) * np.outer(A_dq, A_dq) / (dq @ A_dq) + np.outer(dq, dq)
        else:
            A = c.forgetting * self.A + np.outer(dq, dq)
            values, vectors = np.linalg.eigh(0.5 * (A + A.T))
            A = (vectors * np.maximum(values, 1.0 / c.max_covariance)) @ vectors.T
        self.A = 0.5 * (A + A.T)
        k = np.linalg.solve(self.A, dq)
        self.J = self.J + np.outer(increment.df - self.J @ dq, k)
        return True
