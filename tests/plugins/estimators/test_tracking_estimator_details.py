"""The details of the moving-target estimators, each worked out by hand on a 2 x 2 problem from
the equations in the module docstrings: tracking_kalman's initial and process covariances, its
innovation and its handling of a zero dt; dynamic_broyden's split of the residual between J and
d, its revert rule and its count of reverts; tracking_oracle's reading of the target's image
velocity from the ground truth."""

from __future__ import annotations

import numpy as np

from uvs_core.context import context_for
from uvs_core.records import GroundTruth, Increment
from uvs_core.testing.conformance import LinearWorld
from uvs_plugins.estimators import DynamicBroyden, TrackingKalman, TrackingOracle

M = N = 2


def initialised(cls, **options):
    """An estimator of a 2 x 2 Jacobian that starts from J0 = I and d = 0."""
    estimator = cls(cls.Config(init="identity", **options))
    estimator.initialize(M, N, [])
    return estimator


def step(dq, df, dt: float, t0: float = 1.0) -> Increment:
    return Increment.between(np.zeros(N), np.zeros(M), t0, dq, df, t0 + dt)


# --- tracking_kalman ------------------------------------------------------------------------

def test_a_fresh_tracking_kalman_filter_reports_its_initial_uncertainties_and_no_innovation():
    kalman = initialised(TrackingKalman, initial_std=3.0, initial_velocity_std_px_s=100.0)
    estimate = kalman.estimate()
    np.testing.assert_allclose(estimate.covariance, np.broadcast_to(9.0 * np.eye(N), (M, N, N)))
    assert estimate.info["target_velocity_std_px_s"] == 100.0
    assert estimate.info["innovation_px"] == 0.0


def test_an_update_with_the_arm_at_rest_teaches_the_target_velocity_and_only_predicts_j():
    """phi = [0, 0, dt]: the J block only grows by q_J^2; d's block is the scalar filter
    p = 3^2 + 4^2 = 25, s = p dt^2 + r^2 = 50, k = p dt / s = 0.5, p_post = p - k p dt = 12.5."""
    kalman = initialised(TrackingKalman, initial_std=1.0, state_noise=3.0, initial_velocity_std_px_s=3.0,
                         target_velocity_noise_px_s=4.0, measurement_noise_px=5.0)
    estimate = kalman.update(step(np.zeros(N), [10.0, -20.0], dt=1.0))
    np.testing.assert_allclose(estimate.J, np.eye(M, N))
    np.testing.assert_allclose(estimate.covariance, np.broadcast_to(10.0 * np.eye(N), (M, N, N)))
    np.testing.assert_allclose(estimate.target_velocity, [5.0, -10.0])
    np.testing.assert_allclose(estimate.info["target_velocity_std_px_s"], np.sqrt(12.5))
    np.testing.assert_allclose(estimate.info["innovation_px"], np.sqrt((10.0**2 + 20.0**2) / 2))  # rms, before
    assert estimate.updates == 1


def test_the_tracking_kalman_filter_ignores_an_increment_without_elapsed_time():
    kalman = initialised(TrackingKalman)
    before = kalman.estimate()
    estimate = kalman.update(step([0.01, 0.0], [5.0, 5.0], dt=0.0))
    np.testing.assert_array_equal(estimate.J, before.J)
    np.testing.assert_array_equal(estimate.covariance, before.covariance)
    np.testing.assert_array_equal(estimate.target_velocity, np.zeros(M))
    assert estimate.updates == 0


# --- dynamic_broyden ------------------------------------------------------------------------

def test_a_fresh_dynamic_broyden_has_reverted_nothing():
    assert initialised(DynamicBroyden).estimate().info["reverted"] == 0


def test_an_arm_moving_at_the_velocity_weight_splits_the_residual_half_to_j_and_half_to_d():
    """w = 0.5 rad/s, ||dq|| / dt = 0.25 / 0.5 = w; with alpha = 1 the new [J, d] reproduces df."""
    broyden = initialised(DynamicBroyden, alpha=1.0, velocity_weight_rad_s=0.5)
    dq, dt, df = np.array([0.25, 0.0]), 0.5, np.array([1.25, 1.0])
    residual = df - dq  # J0 = I, d = 0
    estimate = broyden.update(step(dq, df, dt))
    np.testing.assert_allclose(estimate.target_velocity * dt, residual / 2)
    np.testing.assert_allclose((estimate.J - np.eye(M, N)) @ dq, residual / 2)
    np.testing.assert_allclose(estimate.J, [[3.0, 0.0], [2.0, 1.0]])
    assert estimate.updates == 1 and estimate.info["reverted"] == 0


def test_dynamic_broyden_reverts_j_past_max_condition_but_keeps_d_and_counts_each_revert():
    """w = 1, dt = 1, dq = [0, 1]: each step adds half the residual to J[1, 1] and to d[1]. The
    candidates diag(1, 21) and diag(1, 11) both exceed cond 10; d goes 0 -> 20 -> 30."""
    broyden = initialised(DynamicBroyden, alpha=1.0, velocity_weight_rad_s=1.0, max_condition=10.0)
    increment = step([0.0, 1.0], [0.0, 41.0], dt=1.0)
    broyden.update(increment)
    estimate = broyden.update(increment)
    np.testing.assert_array_equal(estimate.J, np.eye(M, N))
    np.testing.assert_allclose(estimate.target_velocity, [0.0, 30.0])
    assert estimate.info["reverted"] == 2
    assert estimate.updates == 2  # d changed: each reverted step still changed the estimate


def test_dynamic_broyden_keeps_a_j_whose_condition_number_equals_max_condition():
    broyden = initialised(DynamicBroyden, alpha=1.0, velocity_weight_rad_s=1.0, max_condition=4.0)
    estimate = broyden.update(step([0.0, 1.0], [0.0, 7.0], dt=1.0))
    np.testing.assert_array_equal(estimate.J, np.diag([1.0, 4.0]))  # cond exactly 4: not exceeded
    assert estimate.info["reverted"] == 0


def test_dynamic_broyden_ignores_an_increment_without_elapsed_time():
    broyden = initialised(DynamicBroyden)
    estimate = broyden.update(step([0.01, 0.0], [5.0, 5.0], dt=0.0))
    np.testing.assert_array_equal(estimate.J, np.eye(M, N))
    np.testing.assert_array_equal(estimate.target_velocity, np.zeros(M))
    assert estimate.updates == 0


# --- tracking_oracle ------------------------------------------------------------------------

class MovingTargetWorld(LinearWorld):
    """A linear world whose ground truth may carry the target's image velocity."""

    def __init__(self, J_true: np.ndarray, velocity=None):
        super().__init__(J_true)
        self.velocity = velocity

    def ground_truth(self) -> GroundTruth:
        truth = super().ground_truth()
        extra = {} if self.velocity is None else {"target_image_velocity_px_s": self.velocity}
        return GroundTruth(truth.cam2world, truth.features, truth.jacobian, extra)


def started_oracle(velocity=None) -> TrackingOracle:
    oracle = TrackingOracle()
    oracle.start_run(context_for("estimator", truth=MovingTargetWorld(np.diag([300.0, 200.0]), velocity)))
    return oracle


def test_the_tracking_oracle_reads_the_target_velocity_of_the_ground_truth():
    oracle = started_oracle(np.array([12.5, -3.0]))
    estimate = oracle.initialize(M, N, [])
    np.testing.assert_array_equal(estimate.J, np.diag([300.0, 200.0]))
    np.testing.assert_array_equal(estimate.target_velocity, [12.5, -3.0])


def test_the_tracking_oracle_takes_the_target_as_still_when_the_truth_gives_no_velocity():
    estimate = started_oracle().initialize(M, N, [])
    np.testing.assert_array_equal(estimate.target_velocity, np.zeros(M))


def test_a_tracking_oracle_not_yet_initialised_has_an_empty_target_velocity():
    estimate = started_oracle(np.array([12.5, -3.0])).estimate()
    assert estimate.J.shape == (0, 0)
    assert estimate.target_velocity.shape == (0,)
