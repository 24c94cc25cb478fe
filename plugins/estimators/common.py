"""Helpers the built-in filters share (the estimator kit they are built on is uvs_core.estimation)."""

from __future__ import annotations

import numpy as np


def shared_rows(P_row: np.ndarray, m: int) -> np.ndarray:
    """The per-row covariance (m, n, n) of a filter whose rows all share one block P_row (n, n)."""
    return np.broadcast_to(P_row, (m, *P_row.shape)).copy()
