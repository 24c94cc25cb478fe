"""Least squares over the most recent increments, ridge-regularised toward the previous estimate
(local least squares, after Farahmand et al. 2007, over a sliding window instead of k nearest
neighbours):

    J = (sum_k df_k dq_k^T + mu J_prev) (sum_k dq_k dq_k^T + mu I)^-1      over the last `window`

Where the window's moves span every direction, the data decide; along directions they do not
excite, the previous estimate is kept (mu is the weight of that prior, in rad^2: 1e-4 weighs it
like one move of 0.01 rad). Biased when the window's samples are not diverse: pair it with
excitation. Units: J px/rad, dq rad, df px.
"""

from __future__ import annotations

import collections

import numpy as np
from pydantic import Field

from uvs_core.estimation import Estimator, EstimatorConfig
from uvs_core.records import Increment


class WindowedLeastSquaresConfig(EstimatorConfig):
    window: int = Field(default=10, ge=1, le=1000, description="how many recent increments the fit uses")
    ridge_rad2: float = Field(default=1e-4, gt=0, description="mu: weight of the previous estimate, rad^2")


class WindowedLeastSquares(Estimator[WindowedLeastSquaresConfig]):
    """Ridge-regularised least squares of J over a sliding window of recent increments."""

    name = "windowed_ls"

    def reset(self, J0: np.ndarray, probes: list[Increment]) -> None:
        self.recent: collections.deque[Increment] = collections.deque(maxlen=self.config.window)

    def diagnostics(self) -> dict:
        return {"window": len(self.recent)}

    def correct(self, increment: Increment) -> bool:
        mu = self.config.ridge_rad2
        self.recent.append(increment)
        DQ = np.column_stack([i.dq for i in self.recent])
        DF = np.column_stack([i.df for i in self.recent])
        A = DQ @ DQ.T + mu * np.eye(self.n)
        self.J = np.linalg.solve(A, (DF @ DQ.T + mu * self.J).T).T  # A is symmetric
        return True
