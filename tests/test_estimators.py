"""The built-in Jacobian estimators: one update of each against a hand computation from its module
docstring, convergence to a constant map, tracking of a drifting one, resistance to feature
outliers, the oracle's ground truth, and the guards every estimator shares (small moves, shapes).

Units as everywhere: J px/rad, dq rad, df px.
"""

import numpy as np
import pytest

from uvs_core.context import RunContext
from uvs_core.errors import ConfigError
from uvs_core.estimation import Estimator
from uvs_core.jacobian import relative_error
from uvs_core.records import Increment
from uvs_core.testing.conformance import LinearWorld
from uvs_plugins.estimators import ESTIMATORS, OracleJacobian, TrackingOracle

BY_NAME = {cls.name: cls for cls in ESTIMATORS}
M, N = 8, 6


def step(dq, df, t1=0.04):
    return Increment.from_deltas(dq, df, t1, 0.04)


def make(name, **options):
    return BY_NAME[name].from_options(**options)


def started(name, m, n, **options):
    """An estimator started from J0 = I (m x n): no probes, every prior explicit."""
    estimator = make(name, init="identity", **options)
    estimator.initialize(m, n, [])
    return estimator


DQ = np.array([0.1, 0.2])  # the tiny cases' joint move, rad: ||dq||^2 = 0.05, dq dq^T = [[.01, .02], [.02, .04]]


# --- a. one update against a hand computation -------------------------------------------------

def test_broyden_one_update():
    # J0 = I, df = (0.3, -0.1): residual df - J dq = (0.2, -0.3); change = alpha r dq^T / |dq|^2
    # = 0.5 / 0.05 * [[.02, .04], [-.03, -.06]] = [[.2, .4], [-.3, -.6]].
    plain = started("broyden", 2, 2, alpha=0.5, max_change_ratio=None, max_condition=None)
    estimate = plain.update(step(DQ, [0.3, -0.1]))
    np.testing.assert_allclose(estimate.J, [[1.2, 0.4], [-0.3, 0.4]], atol=1e-12)
    assert estimate.covariance is None and estimate.updates == 1
    # Trust region 0.2: ||change||_F = sqrt(0.65) = 0.806226 > 0.2 ||I||_F = 0.282843, so the change
    # is scaled by 0.282843 / 0.806226 = 0.350823.
    capped = started("broyden", 2, 2, alpha=0.5, max_change_ratio=0.2, max_condition=None)
    estimate = capped.update(step(DQ, [0.3, -0.1]))
    np.testing.assert_allclose(estimate.J, [[1.070165, 0.140329], [-0.105247, 0.789506]], atol=1e-6)
    assert estimate.info["capped"] == 1 and estimate.info["reverted"] == 0
    # cond([[1.2, .4], [-.3, .4]]) = 2.715 > 2: the uncapped update is reverted, J stays I.
    guarded = started("broyden", 2, 2, alpha=0.5, max_change_ratio=None, max_condition=2.0)
    estimate = guarded.update(step(DQ, [0.3, -0.1]))
    np.testing.assert_array_equal(estimate.J, np.eye(2))
    assert estimate.info["reverted"] == 1


def test_rls_bounded_one_update():
    # A0 = 0.01 I; rho = 0.5: A = 0.005 I + dq dq^T, eigenvalues 0.055 along dq and 0.005 across it.
    # max_covariance = 100 raises the 0.005 to 1 / 100 = 0.01:
    # A = 0.01 I + 0.045 dq dq^T / |dq|^2 = 0.01 I + 0.9 dq dq^T = [[.019, .018], [.018, .046]].
    # dq is an eigenvector: k = A^-1 dq = dq / 0.055 = (1.818182, 3.636364); innovation (0.2, -0.3).
    rls = started("rls", 2, 2, mode="bounded", forgetting=0.5, initial_information=0.01, max_covariance=100.0,
                  measurement_noise_px=0.1)
    estimate = rls.update(step(DQ, [0.3, -0.1]))
    np.testing.assert_allclose(rls.A, [[0.019, 0.018], [0.018, 0.046]], atol=1e-12)
    np.testing.assert_allclose(estimate.J, [[1.363636, 0.727273], [-0.545455, -0.090909]], atol=1e-6)
    # Covariance r^2 A^-1 = 0.01 (100 P_across + P_along / 0.055), P_along = dq dq^T / 0.05
    # = [[.2, .4], [.4, .8]], P_across = I - P_along: [[83.636364, -32.727273], [.., 34.545455]] / 100.
    expected = [[0.836364, -0.327273], [-0.327273, 0.345455]]
    np.testing.assert_allclose(estimate.covariance, [expected, expected], atol=1e-6)
    assert estimate.info["information_min"] == pytest.approx(0.01)


def test_rls_directional_one_update():
    # init explore with probes (0.1, 0) and (0, 0.2) of J0 = I: A0 = 0.01 I + diag(0.01, 0.04)
    # = diag(0.02, 0.05). dq = (0.1, 0.1): A dq = (0.002, 0.005), dq^T A dq = 0.0007, rho = 0.5:
    # A = A0 - 0.5 (A dq)(A dq)^T / 0.0007 + dq dq^T = [[19, 2], [2, 29.5]] / 700.
    # k = A^-1 dq = 700 / 556.5 [[29.5, -2], [-2, 19]] (0.1, 0.1) = (3.459119, 2.138365);
    # innovation df - J0 dq = (0.2, -0.2), so J = I + innovation k^T.
    rls = make("rls", mode="directional", forgetting=0.5, initial_information=0.01, measurement_noise_px=0.1)
    probes = [step([0.1, 0.0], [0.1, 0.0]), step([0.0, 0.2], [0.0, 0.2])]
    np.testing.assert_allclose(rls.initialize(2, 2, probes).J, np.eye(2), atol=1e-12)
    estimate = rls.update(step([0.1, 0.1], [0.3, -0.1]))
    np.testing.assert_allclose(rls.A, np.array([[19.0, 2.0], [2.0, 29.5]]) / 700, atol=1e-12)
    np.testing.assert_allclose(estimate.J, [[1.691824, 0.427673], [-0.691824, 0.572327]], atol=1e-6)
    # r^2 A^-1 = 0.01 * 700 / 556.5 [[29.5, -2], [-2, 19]]
    np.testing.assert_allclose(estimate.covariance[0], [[0.371069, -0.025157], [-0.025157, 0.238994]], atol=1e-6)


def test_adaptive_kalman_sage_husa_one_update():
    # P0 = I, sigma0 = 10, |dq|^2 = 0.05: Q = sigma^2 |dq|^2 I = 5 I, P- = 6 I, r^2 = 0.01.
    # s = 6 * 0.05 + 0.01 = 0.31, k = 6 dq / 0.31 = (1.935484, 3.870968); innovation (0.2, -0.3).
    # P = 6 I - 36 / 0.31 dq dq^T.
    # Sage-Husa, k = 1, b = 0.95: d = 0.05 / (1 - 0.95^2) = 1 / 1.95; mean(nu^2) = 0.065, dq^T P0 dq = 0.05,
    # sample = (0.065 - 0.05 - 0.01) / 0.05^2 = 2, sigma^2 = 100 - (100 - 2) / 1.95 = 49.743590.
    kf = started("adaptive_kalman", 2, 2, method="sage_husa", initial_std=1.0, state_noise_per_rad=10.0,
                 min_state_noise_per_rad=1.0, measurement_noise_px=0.1, forgetting=0.95)
    estimate = kf.update(step(DQ, [0.3, -0.1]))
    np.testing.assert_allclose(estimate.J, [[1.387097, 0.774194], [-0.580645, -0.161290]], atol=1e-6)
    block = [[4.838710, -2.322581], [-2.322581, 1.354839]]
    np.testing.assert_allclose(estimate.covariance, [block, block], atol=1e-6)
    assert estimate.info["state_noise_per_rad"] == pytest.approx(7.052914, abs=1e-6)  # sqrt(49.743590)
    assert estimate.info["fading"] == 1.0


def test_adaptive_kalman_fading_one_update():
    # As above but df = (1.1, -0.8): innovation (1, -1), mean(nu^2) = 1; predicted
    # dq^T P dq + sigma^2 |dq|^4 + r^2 = 0.05 + 100 * 0.0025 + 0.01 = 0.31, phi = 1 / 0.31 = 3.225806.
    # P- = phi I + 5 I = 255/31 I; s = 255/31 * 0.05 + 0.01 = 13.06/31; k = (255 / 13.06) dq
    # = 19.525268 dq; J = I + nu k^T; P = 255/31 (I - 19.525268 dq dq^T). sigma stays 10.
    kf = started("adaptive_kalman", 2, 2, method="fading", initial_std=1.0, state_noise_per_rad=10.0,
                 min_state_noise_per_rad=1.0, measurement_noise_px=0.1)
    estimate = kf.update(step(DQ, [1.1, -0.8]))
    np.testing.assert_allclose(estimate.J, [[2.952527, 3.905054], [-1.952527, -2.905054]], atol=1e-6)
    np.testing.assert_allclose(estimate.covariance[1], [[6.619696, -3.212222], [-3.212222, 1.801363]], atol=1e-6)
    assert estimate.info["fading"] == pytest.approx(100 / 31, abs=1e-12)
    assert estimate.info["state_noise_per_rad"] == pytest.approx(10.0)


def test_robust_kalman_huber_one_update():
    # m = 6 (3 points), n = 2, J0 = eye(6, 2), P_i = I, Q = 10^2 * 0.05 I = 5 I: P- = 6 I,
    # dq^T P- dq = 0.3, r = 0.1, s = 0.31. df chosen so that nu = df - J0 dq = (.1, -.1, .2, -.2, 1.5, 5).
    # median |nu| = 0.2, scale = 1.4826 * 0.2 + 0.1 = 0.39652; c scale = 1.18956, gate scale = 3.17216.
    # k_i = w_i 6 dq / 0.31 (the weight scales the gain). Rows 0-3: w = 1, k = (1.935484, 3.870968),
    # J_i += nu_i k. Row 4: w = 1.18956 / 1.5 = 0.79304, k = (1.534916, 3.069832), J_4 = 1.5 k =
    # (2.302374, 4.604748). Row 5: 5 > 3.17216, gated: J_5 stays 0, P_5 = P- = 6 I.
    kf = started("robust_kalman", 6, 2, loss="huber", huber_threshold=3.0, gate=8.0, initial_std=1.0,
                 state_noise_per_rad=10.0, measurement_noise_px=0.1)
    estimate = kf.update(step(DQ, [0.2, 0.1, 0.2, -0.2, 1.5, 5.0]))
    expected = [[1.193548, 0.387097], [-0.193548, 0.612903], [0.387097, 0.774194], [-0.387097, -0.774194],
                [2.302374, 4.604748], [0.0, 0.0]]
    np.testing.assert_allclose(estimate.J, expected, atol=1e-5)
    full = [[4.838710, -2.322581], [-2.322581, 1.354839]]  # 6 I - 36 / 0.31 dq dq^T
    for i in range(4):
        np.testing.assert_allclose(estimate.covariance[i], full, atol=1e-6)
    # 6 I - w 36 / 0.31 dq dq^T with w = 0.79304
    np.testing.assert_allclose(estimate.covariance[4], [[5.079050, -1.841899], [-1.841899, 2.316201]], atol=1e-5)
    np.testing.assert_allclose(estimate.covariance[5], 6 * np.eye(2), atol=1e-12)
    assert estimate.info["downweighted"] == 0 and estimate.info["gated"] == 1  # 0.79 is not below 1/2


def test_robust_kalman_correntropy_one_update():
    # m = 4, n = 2, J0 = eye(4, 2), P- = 6 I as above (dq^T P- dq = 0.3) but r = 1 px (s = 1.3),
    # kernel 2 px, 3 fixed-point iterations from w = 1 of the residual after the weighted update
    #     e_i = nu_i (1 - w_i 0.3 / 1.3),  w_i = exp(-e_i^2 / 8).
    # nu = (0.1, -0.2, 0.3, 5): for the outlier row e = 3.846154, 4.818411, 4.936647 and
    # w = 0.157377, 0.054906, 0.047534; the small rows end at w = 0.999260, 0.997041, 0.993339.
    # Gate: scale = 1.4826 * 0.25 + 1 = 1.37065, 8 scale = 10.97 > 5: no row gated.
    # k_i = w_i 6 dq / 1.3, J_i += nu_i k_i.
    kf = started("robust_kalman", 4, 2, loss="correntropy", kernel_px=2.0, iterations=3, gate=8.0,
                 initial_std=1.0, state_noise_per_rad=10.0, measurement_noise_px=1.0)
    estimate = kf.update(step(DQ, [0.2, 0.0, 0.3, 5.0]))
    expected = [[1.046120, 0.092239], [-0.092035, 0.815931], [0.137539, 0.275078], [0.109694, 0.219388]]
    np.testing.assert_allclose(estimate.J, expected, atol=1e-5)
    # The outlier row barely learns: P = 6 I - w 36 / 1.3 dq dq^T with w = 0.047534.
    np.testing.assert_allclose(estimate.covariance[3], [[5.986837, -0.026327], [-0.026327, 5.947347]], atol=1e-5)
    assert estimate.info["downweighted"] == 1 and estimate.info["gated"] == 0  # only the outlier is below 1/2


def test_windowed_ls_one_update():
    # window 1, mu = 0.01 rad^2, J_prev = I, dq = (0.1, 0), df = (0.3, -0.1):
    # J = (df dq^T + mu I)(dq dq^T + mu I)^-1 = [[.04, 0], [-.01, .01]] diag(1 / .02, 1 / .01)
    # = [[2, 0], [-0.5, 1]]: column 1 is the mean of the data's df / 0.1 and the prior's; column 2
    # (not excited) keeps the prior.
    wls = started("windowed_ls", 2, 2, window=1, ridge_rad2=0.01)
    estimate = wls.update(step([0.1, 0.0], [0.3, -0.1]))
    np.testing.assert_allclose(estimate.J, [[2.0, 0.0], [-0.5, 1.0]], atol=1e-12)
    assert estimate.covariance is None and estimate.info["window"] == 1
    # The window drops the first increment: dq = (0, 0.1), df = (0.2, 0.4), prior J_prev from above:
    # (df dq^T + mu J_prev)(diag(.01, .02))^-1 = [[.02, .02], [-.005, .05]] diag(100, 50) = [[2, 1], [-0.5, 2.5]].
    estimate = wls.update(step([0.0, 0.1], [0.2, 0.4]))
    np.testing.assert_allclose(estimate.J, [[2.0, 1.0], [-0.5, 2.5]], atol=1e-12)
    assert estimate.info["window"] == 1


# --- b. a constant map and a drifting one -----------------------------------------------------

CASES = [
    pytest.param("kalman", {}, id="kalman"),
    pytest.param("broyden", {}, id="broyden"),
    pytest.param("rls", {"mode": "bounded"}, id="rls-bounded"),
    pytest.param("rls", {"mode": "directional"}, id="rls-directional"),
    pytest.param("adaptive_kalman", {"method": "sage_husa"}, id="adaptive_kalman-sage_husa"),
    pytest.param("adaptive_kalman", {"method": "fading"}, id="adaptive_kalman-fading"),
    pytest.param("robust_kalman", {"loss": "huber"}, id="robust_kalman-huber"),
    pytest.param("robust_kalman", {"loss": "correntropy"}, id="robust_kalman-correntropy"),
    pytest.param("windowed_ls", {}, id="windowed_ls"),
]
STEPS = 300

# Final relative Frobenius error ||J - J_true|| / ||J_true|| with seed 0 (every option at its
# default otherwise), and the bound each test asserts (the largest over seeds 0-19 is in brackets).
# A frozen J0 ends 0.475 off the drifting map.
#                              constant map: measured, bound      drifting map: measured, bound
BOUNDS = {
    "kalman":                    ((0.0037, 0.008), (0.021, 0.04)),   # [0.0044] [0.023]
    "broyden":                   ((0.0043, 0.012), (0.025, 0.05)),   # [0.0076] [0.025]
    "rls-bounded":               ((0.0030, 0.007), (0.034, 0.06)),   # [0.0032] [0.039]
    "rls-directional":           ((0.0013, 0.003), (0.159, 0.20)),   # [0.0014] [0.160]
    "adaptive_kalman-sage_husa": ((0.0050, 0.012), (0.011, 0.025)),  # [0.0064] [0.014]
    "adaptive_kalman-fading":    ((0.0091, 0.020), (0.0068, 0.015)), # [0.0130] [0.0088]
    "robust_kalman-huber":       ((0.0091, 0.020), (0.0068, 0.015)), # [0.0130] [0.0088]
    "robust_kalman-correntropy": ((0.0091, 0.020), (0.0068, 0.015)), # [0.0130] [0.0088]
    "windowed_ls":               ((0.0070, 0.016), (0.0083, 0.020)), # [0.0105] [0.0119]
}
# rls-directional lags the drift: it discounts only the information along each new dq, so its
# memory is several times longer than exponential forgetting's ~1 / (1 - rho) = 20 increments
# (forgetting 0.7 brings it to 0.041). With no outliers and no drift to adapt to, fading's phi stays
# 1 and robust_kalman's weights stay 1: those three are then the same filter (same numbers).


def probed(name, options, J0):
    """The estimator initialised from exact exploratory moves of J0 (0.01 rad per joint)."""
    estimator = make(name, **options)
    moves = estimator.probe_moves(N)
    assert len(moves) == N and np.allclose(np.abs(moves).sum(axis=1), 0.01)
    estimator.initialize(M, N, [step(dq, J0 @ dq, 0.5 * (i + 1)) for i, dq in enumerate(moves)])
    return estimator


def feed(estimator, rng, jacobian_at, noise_px):
    """STEPS increments with dq ~ N(0, 0.01^2) rad, df = J(t) dq + N(0, noise^2) px, t = k / STEPS."""
    for k in range(1, STEPS + 1):
        dq = rng.normal(scale=0.01, size=N)
        df = jacobian_at(k / STEPS) @ dq + rng.normal(scale=noise_px, size=M)
        estimate = estimator.update(step(dq, df, 0.04 * k))
    assert estimate.updates == STEPS and estimate.info["skipped"] == 0
    return estimate


@pytest.mark.parametrize("name, options", CASES)
def test_converges_to_a_constant_map(name, options, request):
    rng = np.random.default_rng(0)
    J_true = rng.normal(scale=200.0, size=(M, N))
    estimate = feed(probed(name, options, J_true), rng, lambda t: J_true, noise_px=0.03)
    bound = BOUNDS[request.node.callspec.id][0][1]
    assert relative_error(estimate.J, J_true) < bound


@pytest.mark.parametrize("name, options", CASES)
def test_tracks_a_drifting_map(name, options, request):
    rng = np.random.default_rng(0)
    J0 = rng.normal(scale=200.0, size=(M, N))
    G = rng.normal(scale=100.0, size=(M, N))  # J(t) = J0 + t G, t from 0 to 1: ||G|| / ||J0|| = 0.5 here
    estimate = feed(probed(name, options, J0), rng, lambda t: J0 + t * G, noise_px=0.0)
    frozen = relative_error(J0, J0 + G)
    assert 0.4 < frozen < 0.6
    error = relative_error(estimate.J, J0 + G)
    assert error < BOUNDS[request.node.callspec.id][1][1]
    assert error < 0.4 * frozen


# --- c. the oracle ----------------------------------------------------------------------------

def test_oracle_refuses_to_run_without_ground_truth():
    oracle = OracleJacobian.from_options()
    with pytest.raises(ConfigError, match="needs the simulator's ground truth.*simulated arm"):
        oracle.start_run(RunContext(0, np.random.default_rng(0), None))
    with pytest.raises(ConfigError, match="simulated arm"):  # nor before any run was started
        oracle.initialize(M, N, [])


@pytest.mark.parametrize("cls", [OracleJacobian, TrackingOracle])
def test_an_oracle_without_ground_truth_is_refused_under_its_own_type(cls):
    refusal = f"^estimator type '{cls.name}' needs the simulator's ground truth"
    with pytest.raises(ConfigError, match=refusal):
        cls.from_options().start_run(RunContext(0, np.random.default_rng(0), None))
    with pytest.raises(ConfigError, match=refusal):  # nor initialised before any run was started
        cls.from_options().initialize(M, N, [])


def test_the_oracle_counts_each_increment_as_an_update_and_gives_floats_for_a_truth_of_integers():
    oracle = OracleJacobian.from_options()
    oracle.start_run(RunContext(0, np.random.default_rng(0), LinearWorld(np.arange(M * N).reshape(M, N))))
    oracle.initialize(M, N, [])
    estimate = oracle.update(step(np.full(N, 0.01), np.zeros(M)))
    assert estimate.updates == 1 and estimate.J.dtype == np.float64
    np.testing.assert_array_equal(estimate.J, np.arange(M * N).reshape(M, N))


def test_oracle_gives_the_true_jacobian():
    rng = np.random.default_rng(5)
    J_true = rng.normal(scale=200.0, size=(M, N))
    oracle = OracleJacobian.from_options()
    oracle.start_run(RunContext(0, np.random.default_rng(0), LinearWorld(J_true)))
    assert oracle.probe_moves(N) == []
    np.testing.assert_array_equal(oracle.initialize(M, N, []).J, J_true)
    q = np.zeros(N)
    for k in range(5):
        q1 = q + rng.normal(scale=0.01, size=N)
        estimate = oracle.update(Increment.between(q, J_true @ q + 3.0, 0.04 * k, q1, J_true @ q1, 0.04 * (k + 1)))
        np.testing.assert_array_equal(estimate.J, J_true)  # whatever df says (here it is off by 3 px)
        q = q1


# --- d. impulsive feature outliers ------------------------------------------------------------

def outlier_run(name, options, seed=0):
    """The constant map of b(i), but every 20th increment (5 %, the last at k = 290 of 300) has one
    point (rows 2p, 2p+1) displaced by 10-20 px in a random direction. Returns the final error."""
    rng = np.random.default_rng(seed)
    J_true = rng.normal(scale=200.0, size=(M, N))
    estimator = probed(name, options, J_true)
    for k in range(STEPS):
        dq = rng.normal(scale=0.01, size=N)
        df = J_true @ dq + rng.normal(scale=0.03, size=M)
        if k % 20 == 10:
            point, size, angle = rng.integers(M // 2), rng.uniform(10, 20), rng.uniform(0, 2 * np.pi)
            df[2 * point:2 * point + 2] += size * np.array([np.cos(angle), np.sin(angle)])
        estimate = estimator.update(step(dq, df, 0.04 * (k + 1)))
    return relative_error(estimate.J, J_true), estimate


@pytest.mark.parametrize("loss", ["huber", "correntropy"])
def test_robust_kalman_resists_feature_outliers(loss):
    # Measured with seed 0 (the ratios hold for seeds 0-9: kalman 7.4-24x, adaptive_kalman 2.9-20x).
    robust, estimate = outlier_run("robust_kalman", {"loss": loss})
    assert robust < 0.02  # measured 0.0087, the same for both losses: the gate rejects all 30 displaced rows
    assert estimate.info["gated"] == 2 * 15  # 15 displaced points, 2 rows each, and no clean row
    paper, _ = outlier_run("kalman", {})
    assert paper > 5 * robust  # measured 0.082: 9.5x
    adaptive, _ = outlier_run("adaptive_kalman", {})
    assert adaptive > 2 * robust  # measured 0.025 (sage_husa): 2.9x


# --- e. the shared guards ---------------------------------------------------------------------

PROBED = [cls.name for cls in ESTIMATORS if not issubclass(cls, OracleJacobian)]
# the estimators of a moving target learn its image velocity from every increment, dq = 0 too
SKIPPING = [name for name in PROBED if BY_NAME[name].target_velocity is Estimator.target_velocity]


@pytest.mark.parametrize("name", SKIPPING)
def test_small_moves_are_skipped_without_changing_anything(name):
    rng = np.random.default_rng(2)
    J_true = rng.normal(scale=200.0, size=(M, N))
    moves = [rng.normal(scale=0.01, size=N) for _ in range(8)]
    tiny = [rng.normal(size=N) for _ in range(3)]
    tiny = [1.5e-4 * t / np.linalg.norm(t) for t in tiny]  # ||dq|| = 1.5e-4 rad < min_dq_rad = 2e-4 (default)
    plain, guarded = probed(name, {}, J_true), probed(name, {}, J_true)
    for dq in moves[:4]:
        plain.update(step(dq, J_true @ dq + 0.1))
        before = guarded.update(step(dq, J_true @ dq + 0.1))
    for dq in tiny:
        after = guarded.update(step(dq, J_true @ dq + 5.0))  # df far off: would move J if it were used
        np.testing.assert_array_equal(after.J, before.J)
        if before.covariance is not None:
            np.testing.assert_array_equal(after.covariance, before.covariance)
    assert after.info["skipped"] == 3 and after.updates == 4 and after.seq == 7
    for dq in moves[4:]:  # nothing hidden moved either (no predict, no window entry)
        a = plain.update(step(dq, J_true @ dq))
        b = guarded.update(step(dq, J_true @ dq))
    np.testing.assert_allclose(b.J, a.J, rtol=1e-12, atol=1e-9)
    assert b.info["skipped"] == 3 and a.info["skipped"] == 0


@pytest.mark.parametrize("name", PROBED)
def test_wrong_shapes_raise_value_error(name):
    estimator = probed(name, {}, np.ones((M, N)))
    with pytest.raises(ValueError, match=r"df: expected shape \(8,\)"):
        estimator.update(step(np.full(N, 0.01), np.zeros(M + 1)))
    with pytest.raises(ValueError, match=r"dq: expected shape \(6,\)"):
        estimator.update(step(np.full(N - 1, 0.01), np.zeros(M)))
    assert estimator.estimate().seq == 0  # neither counted


def test_oracle_rejects_a_wrong_df_shape():
    oracle = OracleJacobian.from_options()
    oracle.start_run(RunContext(0, np.random.default_rng(0), LinearWorld(np.ones((M, N)))))
    oracle.initialize(M, N, [])
    with pytest.raises(ValueError):
        oracle.update(step(np.full(N, 0.01), np.zeros(M + 1)))


@pytest.mark.parametrize("name", PROBED)
def test_an_update_that_overflows_is_undone_state_and_all(name):
    """A correction that leaves J non-finite (after changing the estimator's own state too):
    FloatingPointError, and the estimator goes on exactly as a twin that never saw that
    increment (its covariance too, not only J)."""
    J_true = np.random.default_rng(4).normal(scale=200.0, size=(M, N))
    estimator, twin = probed(name, {}, J_true), probed(name, {}, J_true)
    real = estimator.correct

    def corrupting(increment):
        changed = real(increment)
        estimator.J[0, 0] = np.nan
        return changed

    estimator.correct = corrupting
    dq = np.full(N, 0.01)
    with pytest.raises(FloatingPointError, match="non-finite"):
        estimator.update(step(dq, J_true @ dq + 5.0))
    del estimator.correct
    other = np.array([0.01, -0.02, 0.005, 0.01, 0.0, -0.01])
    a, b = estimator.update(step(other, J_true @ other)), twin.update(step(other, J_true @ other))
    np.testing.assert_array_equal(a.J, b.J)
    if a.covariance is not None:
        np.testing.assert_array_equal(a.covariance, b.covariance)


def test_a_zero_small_move_guard_is_refused():
    with pytest.raises(Exception, match="greater than 0"):
        probed("rls", {"mode": "directional", "min_dq_rad": 0.0}, np.ones((M, N)))


def test_the_package_exports_every_estimator():
    import uvs_plugins.estimators as package
    assert {cls.__name__ for cls in package.ESTIMATORS} <= set(package.__all__)
    assert all(hasattr(package, name) for name in package.__all__)


def test_an_increment_from_deltas_starts_at_the_origin_and_ends_at_t1():
    inc = Increment.from_deltas([0.1, -0.2], [3.0, 4.0, 5.0], t1=2.0, dt=0.5)
    assert (inc.t0, inc.t1, inc.dt) == (1.5, 2.0, 0.5)
    np.testing.assert_array_equal(inc.q0, [0.0, 0.0]), np.testing.assert_array_equal(inc.f0, [0.0, 0.0, 0.0])
    np.testing.assert_array_equal(inc.dq, [0.1, -0.2]), np.testing.assert_array_equal(inc.df, [3.0, 4.0, 5.0])
    default = Increment.from_deltas([1], [2, 3])
    assert (default.t0, default.t1, default.dt) == (0.0, 0.0, 0.0)
    assert default.dq.dtype == np.float64 and default.df.dtype == np.float64


def test_an_increment_between_two_samples_names_the_field_that_is_wrong():
    good = dict(q0=[0.0, 0.1], f0=[1.0, 2.0, 3.0], t0=0.0, q1=[0.2, 0.3], f1=[1.5, 2.5, 3.5], t1=0.04)
    inc = Increment.between(**good)
    assert inc.after_gap is False and inc.dt == pytest.approx(0.04)
    np.testing.assert_allclose(inc.dq, [0.2, 0.2]), np.testing.assert_allclose(inc.df, [0.5, 0.5, 0.5])
    assert Increment.between(**good, after_gap=True).after_gap is True
    for field in ("q0", "f0", "q1", "f1"):
        bad = {**good, field: [np.nan] * len(good[field])}
        with pytest.raises(ValueError, match=f"^increment {field}: contains non-finite values"):
            Increment.between(**bad)
    with pytest.raises(ValueError, match=r"^increment q1: expected shape \(2,\), got \(3,\)"):
        Increment.between(**{**good, "q1": [0.0, 0.0, 0.0]})
    with pytest.raises(ValueError, match=r"^increment f1: expected shape \(3,\), got \(2,\)"):
        Increment.between(**{**good, "f1": [0.0, 0.0]})
