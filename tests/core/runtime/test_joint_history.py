"""Pairing a frame with the joint state at its capture time (joint_history.py)."""

import numpy as np

from uvs_core.records import JointState
from uvs_core.runtime.joint_history import JointHistory, interpolate


def _state(t, q, q_dot=None, seq=0):
    q = np.full(6, float(q)) if np.isscalar(q) else np.asarray(q, float)
    return JointState(q, np.zeros(6) if q_dot is None else np.asarray(q_dot, float), t, seq)


def test_interpolation_is_exact_for_constant_velocity():
    velocity = np.array([0.3, -0.2, 0.1, 0.0, 0.5, -1.0])
    history = JointHistory()
    for k in range(20):  # 5 ms samples
        t = 0.005 * k
        history.add(_state(t, velocity * t + 1.0, velocity, seq=k + 1))
    paired = history.at(0.0337)
    assert paired.how == "interpolated"
    np.testing.assert_allclose(paired.state.q, velocity * 0.0337 + 1.0, atol=1e-12)
    np.testing.assert_allclose(paired.state.q_dot, velocity)
    assert paired.state.timestamp == 0.0337
    assert paired.state.seq == 8  # the sample after the requested time


def test_interpolate_weights_the_nearer_sample_more():
    state = interpolate(_state(1.0, 0.0, 0.0), _state(2.0, 10.0, 4.0), 1.25)
    np.testing.assert_allclose(state.q, 2.5)
    np.testing.assert_allclose(state.q_dot, 1.0)


def test_exact_sample_times_and_times_outside_the_history():
    history = JointHistory()
    for k in range(5):
        history.add(_state(float(k), float(k), seq=k + 1))
    assert history.at(2.0).how == "exact" and history.at(2.0).state.q[0] == 2.0
    assert history.at(4.0).how == "exact"
    late = history.at(4.5)
    assert late.how == "after_newest" and late.state.q[0] == 4.0
    early = history.at(-1.0)
    assert early.how == "before_oldest" and early.state.q[0] == 0.0
    assert JointHistory().at(1.0) is None


def test_out_of_order_samples_are_ignored_and_capacity_bounds_the_history():
    history = JointHistory(capacity=4)
    for t in (0.0, 1.0, 0.5, 1.0, 2.0, 3.0, 4.0):
        history.add(_state(t, t))
    assert len(history) == 4
    assert [history.at(t).state.q[0] for t in (1.0, 2.0, 3.0, 4.0)] == [1.0, 2.0, 3.0, 4.0]
    assert history.at(0.5).how == "before_oldest"  # dropped from the ring
    np.testing.assert_allclose(history.at(1.5).state.q, 1.5)
