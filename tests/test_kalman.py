"""The paper's Kalman filter (Algorithm 1) against a hand-computed update."""

import numpy as np
import pytest

from uvs_core.records import Increment
from uvs_core.testing.paper_kalman import paper_form_update
from uvs_plugins.estimators import KalmanJacobian


def step(dq, df):
    return Increment.from_deltas(dq, df, 0.04, 0.04)


def make(**options):
    return KalmanJacobian.from_options(**{"init": "identity", "initial_std": 1.0, "state_noise": 1.0,
                                          "measurement_noise_px": 0.1, **options})


def test_one_update_matches_hand_computation():
    # m = n = 2, x0 = rows of I, P0 = I, Q = I -> P- = 2 I, R = 0.01 I, dq = (0.1, 0.2).
    # S = (2 * |dq|^2 + 0.01) I = 0.11 I, K = P- H^T / 0.11, so row i moves by
    # (2 / 0.11) * (df_i - j_i . dq) * dq.
    kf = make()
    kf.initialize(2, 2, [])
    J = kf.update(step(np.array([0.1, 0.2]), np.array([0.3, -0.1]))).J
    np.testing.assert_allclose(J, [[1.363636, 0.727273], [-0.545455, -0.090909]], atol=1e-6)
    block = [[1.636364, -0.727273], [-0.727273, 0.545455]]  # 2 (I - (2 / 0.11) dq dq^T)
    np.testing.assert_allclose(kf.P[:2, :2], block, atol=1e-6)
    np.testing.assert_allclose(kf.P[2:, 2:], block, atol=1e-6)
    np.testing.assert_allclose(kf.P[:2, 2:], 0.0, atol=1e-12)


def test_state_is_rows_stacked_and_h_is_blockdiag():
    kf = make()
    kf.initialize(8, 6, [])
    assert kf.x.shape == (48,) and kf.P.shape == (48, 48)
    np.testing.assert_array_equal(kf.J, np.eye(8, 6))


def test_converges_to_a_constant_jacobian():
    rng = np.random.default_rng(3)
    J_true = rng.normal(scale=200.0, size=(8, 6))
    kf = make(state_noise=0.1, initial_std=1000.0)  # a weak prior: J0 = I is far off
    kf.initialize(8, 6, [])
    for _ in range(200):
        dq = rng.normal(scale=0.01, size=6)
        kf.update(step(dq, J_true @ dq + rng.normal(scale=0.1, size=8)))
    assert np.linalg.norm(kf.J - J_true) / np.linalg.norm(J_true) < 0.01


def test_explore_init_solves_the_probes():
    J_true = np.arange(48.0).reshape(8, 6)
    kf = make(init="explore", explore_step_rad=0.01)
    moves = kf.probe_moves(6)
    assert len(moves) == 6 and np.allclose(moves[2], 0.01 * np.eye(6)[2])
    J0 = kf.initialize(8, 6, [step(dq, J_true @ dq) for dq in moves]).J
    np.testing.assert_allclose(J0, J_true, atol=1e-9)
    with pytest.raises(ValueError, match="do not move all 6 joints"):
        kf.initialize(8, 6, [step(dq, J_true @ dq) for dq in moves[:5]])


def test_tiny_moves_are_skipped_and_bad_numbers_rejected():
    kf = make(min_dq_rad=1e-3)
    kf.initialize(8, 6, [])
    estimate = kf.update(step(np.full(6, 1e-5), np.ones(8)))
    assert estimate.updates == 0 and kf.skipped == 1
    np.testing.assert_array_equal(kf.P, np.eye(48))  # no predict either
    with pytest.raises(ValueError, match="f1: contains non-finite"):
        kf.update(step(np.full(6, 0.01), np.full(8, np.inf)))
    with pytest.raises(ValueError, match=r"dq: expected shape \(6,\)"):
        kf.update(step(np.zeros(5), np.zeros(8)))


def test_the_block_form_equals_the_paper_form_over_many_updates():
    rng = np.random.default_rng(7)
    kf = make(init="explore", state_noise=0.7, measurement_noise_px=0.2, initial_std=5.0)
    J_true = rng.normal(scale=300.0, size=(8, 6))
    kf.initialize(8, 6, [step(dq, J_true @ dq) for dq in kf.probe_moves(6)])
    x, P = kf.x.copy(), kf.P.copy()
    for _ in range(300):
        dq = rng.normal(scale=0.01, size=6)
        df = J_true @ dq + rng.normal(scale=0.2, size=8)
        kf.update(step(dq, df))
        x, P = paper_form_update(x, P, dq, df, 0.7, 0.2)
    np.testing.assert_allclose(kf.x, x, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(kf.P, P, rtol=1e-7, atol=1e-9)


def test_the_prior_std_sets_the_starting_covariance_and_the_innovation_is_reported_before_the_correction():
    kf = make(initial_std=2.0)
    started = kf.initialize(2, 2, [])
    np.testing.assert_allclose(kf.P, 4.0 * np.eye(4))  # initial_std^2 per entry of J
    assert started.info["innovation_px"] == 0.0
    # J = I: the innovation df - J dq = (0.3 - 0.1, -0.1 - 0.2); its RMS over the m = 2 rows, in px
    updated = kf.update(step(np.array([0.1, 0.2]), np.array([0.3, -0.1])))
    assert updated.info["innovation_px"] == pytest.approx(np.sqrt((0.2**2 + 0.3**2) / 2), rel=1e-12)
