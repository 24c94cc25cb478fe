"""Jacobian helpers shared by the core (the goal Jacobian) and estimator plugins (J0)."""

from __future__ import annotations

import numpy as np

from .records import Increment, as_vector


def least_squares_jacobian(m: int, n: int, probes: list[Increment], who: str) -> np.ndarray:
    """J (m, n), px/rad, with J dq_k ~= df_k in the least-squares sense over the probes; every
    joint must have been moved. ValueError naming `who` otherwise."""
    if not probes:
        raise ValueError(f"{who}: needs exploratory moves, none were executed")
    DQ = np.column_stack([as_vector(p.dq, n, f"{who}: probe dq") for p in probes])
    DF = np.column_stack([as_vector(p.df, m, f"{who}: probe df") for p in probes])
    if np.linalg.matrix_rank(DQ, tol=1e-9) < n:
        raise ValueError(f"{who}: the {len(probes)} exploratory moves do not move all {n} joints")
    return DF @ np.linalg.pinv(DQ)


def relative_error(J_hat: np.ndarray, J: np.ndarray) -> float:
    """||J_hat - J||_F / ||J||_F: how the record and the benchmarks score an estimate."""
    return float(np.linalg.norm(np.asarray(J_hat) - J) / np.linalg.norm(J))
