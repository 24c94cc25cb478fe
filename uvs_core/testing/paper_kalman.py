"""The paper's Kalman update (Algorithm 1) written out over all m*n states: the reference the
block-diagonal filter of uvs_plugins.estimators is tested and timed against."""

from __future__ import annotations

import numpy as np


def paper_form_update(x, P, dq, df, q_std, r_std):
    """Algorithm 1 written out over all m*n states, as in the paper (the reference)."""
    m, mn = df.size, x.size
    H = np.kron(np.eye(m), dq[None, :])  # blockdiag(dq^T, ..., dq^T)
    P_prior = P + q_std**2 * np.eye(mn)
    K = P_prior @ H.T @ np.linalg.inv(H @ P_prior @ H.T + r_std**2 * np.eye(m))
    return x + K @ (df - H @ x), (np.eye(mn) - K @ H) @ P_prior
