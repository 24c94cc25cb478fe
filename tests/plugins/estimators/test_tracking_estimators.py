"""The estimators of a moving target (tracking_kalman, dynamic_broyden) on a known linear map
plus a known constant target image velocity: each recovers both J and d."""

from __future__ import annotations

import numpy as np
import pytest

from uvs_core.records import Increment
from uvs_plugins.estimators import DynamicBroyden, KalmanJacobian, TrackingKalman

M, N, DT = 8, 6, 0.02


def known_world(seed: int = 0):
    rng = np.random.default_rng(seed)
    J = rng.normal(0, 300, (M, N))  # px/rad, the size of the paper scenario's
    d = rng.normal(0, 30, M)        # px/s: a target moving ~30 px/s in the image
    return rng, J, d


def still_probes(J: np.ndarray) -> list[Increment]:
    """Exploratory moves of a still target (as the suite's tracking tasks take them)."""
    return [Increment.from_deltas(0.01 * e, J @ (0.01 * e), t1=0.1 * (k + 1), dt=0.1)
            for k, e in enumerate(np.eye(N))]


def feed(estimator, rng, J, d, steps: int, noise_px: float):
    q, t = np.zeros(N), 1.0
    estimate = None
    for _ in range(steps):
        dq = rng.normal(0, 2e-3, N)  # an arm moving ~0.1 rad/s in random directions
        df = J @ dq + d * DT + rng.normal(0, noise_px, M)
        estimate = estimator.update(Increment.between(q, np.zeros(M), t, q + dq, df, t + DT))
        q, t = q + dq, t + DT
    return estimate


CONSTANT_VELOCITY = {TrackingKalman: {"measurement_noise_px": 0.05, "target_velocity_noise_px_s": 1.0},
                     DynamicBroyden: {}}
# the bounds on ||J_hat - J|| / ||J|| and ||d_hat - d|| / ||d||: a filter averages the noise out, a
# secant update with gain alpha follows each noisy increment
BOUNDS = {TrackingKalman: (0.02, 0.05), DynamicBroyden: (0.05, 0.1)}


@pytest.mark.parametrize("cls", [TrackingKalman, DynamicBroyden])
def test_recovers_the_jacobian_and_the_target_velocity(cls):
    rng, J, d = known_world()
    J0 = J * (1 + rng.normal(0, 0.2, J.shape))  # a 20 % wrong start
    estimator = cls(cls.Config(init="identity", **CONSTANT_VELOCITY[cls]))
    estimator.initialize(M, N, [])
    estimator.J = J0.copy()
    estimate = feed(estimator, rng, J, d, 1500, noise_px=0.05)
    j_bound, d_bound = BOUNDS[cls]
    assert np.linalg.norm(estimate.J - J) / np.linalg.norm(J) < j_bound
    assert np.linalg.norm(estimate.target_velocity - d) / np.linalg.norm(d) < d_bound


@pytest.mark.parametrize("cls", [TrackingKalman, DynamicBroyden])
def test_learns_the_target_velocity_with_the_arm_at_rest(cls):
    """dq = 0 carries no information on J, but all of it on d: no increment is skipped."""
    _, J, d = known_world(1)
    estimator = cls()
    estimator.initialize(M, N, still_probes(J))
    q, t = np.zeros(N), 1.0
    for _ in range(200):
        estimate = estimator.update(Increment.between(q, np.zeros(M), t, q, d * DT, t + DT))
        t += DT
    assert np.allclose(estimate.target_velocity, d, atol=0.5)
    assert np.linalg.norm(estimate.J - J) / np.linalg.norm(J) < 1e-6  # J untouched


def test_a_static_estimator_learns_the_target_motion_into_j():
    """What ignoring target motion costs: the Kalman filter of J alone, on the same data, ends
    with a J_hat far from J."""
    rng, J, d = known_world()
    estimator = KalmanJacobian()
    estimator.initialize(M, N, still_probes(J))
    estimate = feed(estimator, rng, J, d, 1500, noise_px=0.05)
    assert estimate.target_velocity is None
    assert np.linalg.norm(estimate.J - J) / np.linalg.norm(J) > 0.05
