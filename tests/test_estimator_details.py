"""Details of the built-in estimators that the one-update tests of test_estimators.py leave open:
the initial covariance for an initial_std other than 1, the bounds of the adaptive Kalman filter
(fading's phi >= 1, Sage-Husa's clip of sigma to [min, max]), Broyden's counters over several
updates, its guards exactly at their thresholds and from a zero Jacobian, the error its update
raises on overflow, and the robust Kalman filter's weights at the Huber threshold, at 1/2, at the
gate, below 1 px, and with a kernel other than 2 px.

Units as everywhere: J px/rad, dq rad, df px. DQ = (0.1, 0.2): ||dq||^2 = 0.05,
dq dq^T = [[.01, .02], [.02, .04]].
"""

import numpy as np
import pytest
from test_estimators import BY_NAME, DQ, started, step  # the one-update tests' helpers

# --- the initial covariance ---------------------------------------------------------------------

@pytest.mark.parametrize("name", ["kalman", "adaptive_kalman", "robust_kalman"])
def test_the_initial_covariance_of_every_row_is_initial_std_squared_times_identity(name):
    estimate = started(name, 3, 2, initial_std=2.0).estimate()
    np.testing.assert_allclose(estimate.covariance, [4 * np.eye(2)] * 3, atol=1e-12)


# --- adaptive_kalman ----------------------------------------------------------------------------

def adaptive(method, **options):
    """P0 = I, sigma0 = 10 px/rad per rad, r = 0.1 px: with DQ, Q = 5 I, P- = 6 I, r^2 = 0.01."""
    return started("adaptive_kalman", 2, 2, method=method, initial_std=1.0, state_noise_per_rad=10.0,
                   measurement_noise_px=0.1, **{"min_state_noise_per_rad": 1.0, **options})


def test_fading_never_shrinks_the_prior_when_the_innovations_are_smaller_than_predicted():
    # df = J dq: no innovation, mean(nu^2) / predicted = 0, so phi = max(1, 0) = 1 and the update
    # is the plain one: P- = 6 I, s = 0.31, P = 6 I - 36 / 0.31 dq dq^T; J does not move.
    estimate = adaptive("fading").update(step(DQ, DQ))
    assert estimate.info["fading"] == 1.0
    np.testing.assert_allclose(estimate.J, np.eye(2), atol=1e-12)
    block = [[4.838710, -2.322581], [-2.322581, 1.354839]]
    np.testing.assert_allclose(estimate.covariance, [block, block], atol=1e-6)


def test_sage_husa_clips_the_state_noise_to_its_maximum():
    # innovation (2, -2): mean(nu^2) = 4, sample = (4 - 0.05 - 0.01) / 0.05^2 = 1576,
    # sigma^2 = 100 + (1576 - 100) / 1.95 = 856.9 > 20^2: clipped to 400.
    estimate = adaptive("sage_husa", max_state_noise_per_rad=20.0).update(step(DQ, DQ + [2.0, -2.0]))
    assert estimate.info["state_noise_per_rad"] == pytest.approx(20.0, abs=1e-12)


def test_sage_husa_clips_the_state_noise_to_its_minimum():
    # no innovation: sample = (0 - 0.05 - 0.01) / 0.05^2 = -24, sigma^2 = 100 - 124 / 1.95 = 36.41 < 7^2:
    # clipped to 49.
    estimate = adaptive("sage_husa", min_state_noise_per_rad=7.0).update(step(DQ, DQ))
    assert estimate.info["state_noise_per_rad"] == pytest.approx(7.0, abs=1e-12)


# --- broyden ------------------------------------------------------------------------------------

def broyden(m=2, n=2, **options):
    return started("broyden", m, n, **{"alpha": 0.5, "max_change_ratio": None, "max_condition": None, **options})


def test_broyden_counts_every_capped_update_and_caps_each_at_the_ratio_of_the_current_norm():
    estimator = broyden(max_change_ratio=0.2)
    before = estimator.estimate().J
    for count in (1, 2):
        after = estimator.update(step(DQ, [0.3, -0.1]))  # the change is about 3 times the cap both times
        assert np.linalg.norm(after.J - before) == pytest.approx(0.2 * np.linalg.norm(before), rel=1e-12)
        assert after.info["capped"] == count
        before = after.J


def test_broyden_counts_every_reverted_update_and_reverted_updates_do_not_count_as_updates():
    # cond([[1.2, .4], [-.3, .4]]) = 2.715 > 2 (test_estimators): reverted, both times, J stays I.
    estimator = broyden(max_condition=2.0)
    for _ in range(2):
        estimate = estimator.update(step(DQ, [0.3, -0.1]))
    np.testing.assert_array_equal(estimate.J, np.eye(2))
    assert estimate.info["reverted"] == 2 and estimate.updates == 0


def test_broyden_keeps_an_update_whose_condition_number_is_exactly_the_maximum():
    # alpha 1, dq = (0.5, 0), df = (1, 0): residual (0.5, 0), change = [[1, 0], [0, 0]], J = diag(2, 1):
    # cond = 2 = max_condition, not above it.
    estimate = broyden(alpha=1.0, max_condition=2.0).update(step([0.5, 0.0], [1.0, 0.0]))
    np.testing.assert_array_equal(estimate.J, np.diag([2.0, 1.0]))
    assert estimate.info["reverted"] == 0 and estimate.updates == 1


def test_broyden_does_not_count_a_change_exactly_at_the_trust_region_as_capped():
    # J0 = [[1]], alpha 1, dq = 0.5, df = 1: change = 0.5 * 0.5 / 0.25 = 1 = 1.0 * ||J0||.
    estimate = broyden(1, 1, alpha=1.0, max_change_ratio=1.0).update(step([0.5], [1.0]))
    np.testing.assert_array_equal(estimate.J, [[2.0]])
    assert estimate.info["capped"] == 0


def test_broyden_learns_from_a_zero_jacobian_although_its_trust_region_is_zero():
    # Probes that see no feature move give J0 = 0; the cap 0.2 ||J0|| = 0 is then no cap at all:
    # change = 0.5 / 0.05 df dq^T with df = (0.3, -0.1).
    estimator = BY_NAME["broyden"].from_options(alpha=0.5, max_change_ratio=0.2, max_condition=None)
    probes = [step(move, np.zeros(2)) for move in 0.01 * np.eye(2)]
    np.testing.assert_array_equal(estimator.initialize(2, 2, probes).J, np.zeros((2, 2)))
    estimate = estimator.update(step(DQ, [0.3, -0.1]))
    np.testing.assert_allclose(estimate.J, [[0.3, 0.6], [-0.1, -0.2]], atol=1e-12)
    assert estimate.info["capped"] == 0


def test_broyden_correct_says_the_update_overflowed():
    # change[0, 1] = 0.5 * 1e308 * 0.2 / 0.05 = 2e308: not a float. (update() catches it and reports
    # its own message; this is what the hook itself raises to whoever calls it.)
    estimator = broyden()
    with np.errstate(over="ignore"), pytest.raises(FloatingPointError, match="^the update overflowed$"):
        estimator.correct(step(DQ, [1e308, 0.0]))
    np.testing.assert_array_equal(estimator.J, np.eye(2))


# --- robust_kalman ------------------------------------------------------------------------------

def robust(**options):
    """m = 4, n = 2, J0 = eye(4, 2), P0 = I, Q = 10^2 * 0.05 I: P- = 6 I, dq^T P- dq = 0.3;
    r = 0.5 px: s = 0.55. Rows 0-2 get no innovation, so median |nu| = 0 and scale = r = 0.5."""
    return started("robust_kalman", 4, 2, initial_std=1.0, state_noise_per_rad=10.0,
                   **{"measurement_noise_px": 0.5, "loss": "huber", "gate": 8.0, **options})


def with_outlier(nu):
    """df for J0 = eye(4, 2) and DQ whose innovation is (0, 0, 0, nu)."""
    return [0.1, 0.2, 0.0, nu]


def assert_outlier_row_weighted(estimate, J_row, covariance):
    np.testing.assert_allclose(estimate.J[3], J_row, atol=1e-6)
    np.testing.assert_allclose(estimate.covariance[3], covariance, atol=1e-6)
    np.testing.assert_allclose(estimate.J[:3], np.eye(4, 2)[:3], atol=1e-12)


def test_huber_weighs_an_innovation_below_one_pixel_by_threshold_over_its_size():
    # c scale = 1 * 0.5; |nu| = 0.8: w = 0.5 / 0.8 = 0.625, J_3 = w 6 / 0.55 * 0.8 dq = 5.454545 dq,
    # P_3 = 6 I - w 36 / 0.55 dq dq^T.
    estimate = robust(huber_threshold=1.0).update(step(DQ, with_outlier(0.8)))
    assert_outlier_row_weighted(estimate, [0.545455, 1.090909], [[5.590909, -0.818182], [-0.818182, 4.363636]])
    assert estimate.info["downweighted"] == 0


def test_a_huber_weight_of_exactly_one_half_is_not_counted_as_downweighted():
    # c scale = 2 * 0.5 = 1, |nu| = 2: w = 1 / 2, J_3 = w 6 / 0.55 * 2 dq = 10.909091 dq.
    estimate = robust(huber_threshold=2.0).update(step(DQ, with_outlier(2.0)))
    assert_outlier_row_weighted(estimate, [1.090909, 2.181818], [[5.672727, -0.654545], [-0.654545, 4.690909]])
    assert estimate.info["downweighted"] == 0 and estimate.info["gated"] == 0


def test_a_row_whose_innovation_is_exactly_at_the_gate_is_weighted_not_gated():
    # gate scale = 4 * 0.5 = 2 = |nu|: kept, with the Huber weight 3 * 0.5 / 2 = 0.75.
    estimate = robust(huber_threshold=3.0, gate=4.0).update(step(DQ, with_outlier(2.0)))
    assert_outlier_row_weighted(estimate, [1.636364, 3.272727], [[5.509091, -0.981818], [-0.981818, 4.036364]])
    assert estimate.info["gated"] == 0


def test_a_row_whose_innovation_is_exactly_at_a_tiny_huber_threshold_keeps_full_weight():
    # w = 1 for |nu| <= c scale, however small c is: here c scale = 1e-305 * 0.5, below the floor
    # (1e-300) that keeps c scale / |nu| finite, and |nu| equals it. Full weight: P_3 = 6 I - 36 / 0.55 dq dq^T.
    threshold = 1e-305
    estimate = robust(huber_threshold=threshold).update(step(DQ, with_outlier(threshold * 0.5)))
    np.testing.assert_allclose(estimate.covariance[3], [[5.345455, -1.309091], [-1.309091, 3.381818]], atol=1e-6)
    assert estimate.info["downweighted"] == 0


def test_the_downweighted_count_adds_up_over_updates():
    # |nu| = 3 > c scale = 1: w = 1/3 < 1/2 in each update (row 3, then row 2, which the first left at 0).
    estimator = robust(huber_threshold=2.0)
    first = estimator.update(step(DQ, with_outlier(3.0)))
    assert first.info["downweighted"] == 1
    second = estimator.update(step(DQ, [0.1, 0.2, 3.0, first.J[3] @ DQ]))
    assert second.info["downweighted"] == 2 and second.info["gated"] == 0


def test_correntropy_weights_follow_the_kernel_width():
    # m = n = 2, J0 = I, P- = 6 I, r = 1 px (s = 1.3), kernel 1 px, one fixed-point iteration:
    # nu = (1.3, 0), e_0 = 1.3 (1 - 0.3 / 1.3) = 1, w_0 = exp(-1 / 2) = 0.606531 (w_1 = 1, e_1 = 0).
    # J_0 = e_1 + w_0 6 / 1.3 * 1.3 dq = (1 + 0.6 w_0, 1.2 w_0); P_0 = 6 I - w_0 36 / 1.3 dq dq^T.
    kf = started("robust_kalman", 2, 2, loss="correntropy", kernel_px=1.0, iterations=1, gate=8.0,
                 initial_std=1.0, state_noise_per_rad=10.0, measurement_noise_px=1.0)
    estimate = kf.update(step(DQ, [1.4, 0.2]))
    np.testing.assert_allclose(estimate.J, [[1.363918, 0.727837], [0.0, 1.0]], atol=1e-6)
    np.testing.assert_allclose(estimate.covariance[0], [[5.832038, -0.335925], [-0.335925, 5.328151]], atol=1e-6)
