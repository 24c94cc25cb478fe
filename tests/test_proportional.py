"""The proportional law u = lambda pinv(J) e with a direction-preserving clamp."""

import numpy as np

from uvs_core.records import ControlInput, JacobianEstimate, JointState, clamp_preserving_direction
from uvs_plugins.proportional import Proportional, pinv_apply

JOINTS = JointState(np.zeros(6), np.zeros(6), 0.0, 0)
RANGE = np.tile([-np.pi, np.pi], (6, 1))


def inputs(f, f_star, J, limits, goal_jacobian=None):
    return ControlInput(np.asarray(f, float), np.asarray(f_star, float), JacobianEstimate(J, 0.0, 0), JOINTS,
                        limits, RANGE, 0.02, goal_jacobian)


def test_law_is_gain_times_pseudo_inverse_times_error():
    rng = np.random.default_rng(0)
    J = rng.normal(size=(8, 6))
    f, f_star = rng.normal(size=8), rng.normal(size=8)
    u = Proportional.from_options(gain=0.7).command(inputs(f, f_star, J, np.full(6, 1e9)))
    np.testing.assert_allclose(u, 0.7 * np.linalg.pinv(J) @ (f_star - f))


def test_clamp_keeps_direction_and_respects_every_limit():
    u = np.array([4.0, -1.0, 0.5, 0, 0, 0])
    limits = np.array([2.0, 2.0, 0.1, 1, 1, 1])
    clamped = clamp_preserving_direction(u, limits)
    assert np.all(np.abs(clamped) <= limits + 1e-12)
    np.testing.assert_allclose(clamped / np.linalg.norm(clamped), u / np.linalg.norm(u))
    np.testing.assert_array_equal(clamp_preserving_direction(u * 0.01, limits), u * 0.01)


def test_small_singular_values_are_ignored():
    J = np.diag([100.0, 1e-6, 0, 0, 0, 0])[:, :6]
    J = np.vstack([J, np.zeros((2, 6))])
    u = Proportional.from_options(gain=1.0, rcond=1e-3).command(inputs(np.zeros(8), np.ones(8), J, np.full(6, 10.0)))
    assert abs(u[1]) < 1e-12 and np.isclose(u[0], 0.01)


def test_pinv_apply_matches_numpy_pinv_including_the_cutoff():
    from uvs_plugins.proportional import pinv_apply

    rng = np.random.default_rng(5)
    for rank in (6, 4):
        J = rng.normal(size=(8, rank)) @ rng.normal(size=(rank, 6)) * 300.0
        e = rng.normal(size=8)
        np.testing.assert_allclose(pinv_apply(J, e, 1e-3), np.linalg.pinv(J, rcond=1e-3) @ e, rtol=1e-9, atol=1e-12)


def test_the_command_is_clamped_to_the_arms_limits_and_to_the_extra_one_keeping_its_direction():
    rng = np.random.default_rng(1)
    J = rng.normal(size=(8, 6))
    f, f_star = rng.normal(size=8), rng.normal(size=8) * 100
    free = 0.5 * np.linalg.pinv(J) @ (f_star - f)
    arm_limits = np.full(6, 0.2 * np.max(np.abs(free)))
    clamped = Proportional.from_options(gain=0.5).command(inputs(f, f_star, J, arm_limits))
    np.testing.assert_allclose(clamped, free * 0.2)  # the whole command slowed, not clipped per joint
    extra = Proportional.from_options(gain=0.5, max_joint_velocity_rad_s=0.1 * np.max(np.abs(free)))
    np.testing.assert_allclose(extra.command(inputs(f, f_star, J, arm_limits)), free * 0.1)
    # the extra clamp only lowers the arm's limits, never raises them
    loose = Proportional.from_options(gain=0.5, max_joint_velocity_rad_s=1e9)
    np.testing.assert_allclose(loose.command(inputs(f, f_star, J, arm_limits)), free * 0.2)


def test_the_goal_jacobian_is_required_when_the_law_inverts_it():
    import pytest

    J = np.eye(8, 6)
    for choice in ("goal", "mean", "blend"):
        with pytest.raises(ValueError, match=f"proportional: jacobian '{choice}' needs the goal Jacobian, "
                                             "and the schedule gave none"):
            Proportional.from_options(jacobian=choice).command(inputs(np.zeros(8), np.ones(8), J, np.full(6, 1.0)))


def test_the_cutoff_is_relative_to_the_largest_singular_value_and_a_zero_jacobian_commands_nothing():
    U, _, Vt = np.linalg.svd(np.random.default_rng(3).normal(size=(8, 6)), full_matrices=False)
    J = U @ np.diag([100.0, 50, 20, 10, 1, 0.05]) @ Vt  # 0.05 < 1e-3 * 100: dropped
    e = np.random.default_rng(4).normal(size=8)
    u = Proportional.from_options(gain=1.0, rcond=1e-3).command(inputs(np.zeros(8), e, J, np.full(6, 1e9)))
    np.testing.assert_allclose(u, np.linalg.pinv(J, rcond=1e-3) @ e, rtol=1e-9)
    assert abs(Vt[5] @ u) < 1e-9  # nothing along the dropped direction
    zero = Proportional.from_options(gain=1.0).command(inputs(np.zeros(8), e, np.zeros((8, 6)), np.full(6, 1.0)))
    np.testing.assert_array_equal(zero, np.zeros(6))


def test_feed_forward_subtracts_the_estimated_target_motion_before_inverting():
    rng = np.random.default_rng(3)
    J = rng.normal(size=(8, 6)) * 100
    J[:, 5] *= 0.1  # a small singular value (above the cutoff), so that the damping changes the inverse
    f, f_star, d_hat = rng.normal(size=8), rng.normal(size=8), rng.normal(size=8) * 30
    moving = ControlInput(f, f_star, JacobianEstimate(J, 0.0, 0, target_velocity=d_hat), JOINTS, np.full(6, 1e9),
                          RANGE, 0.02)
    law = Proportional.from_options(gain=0.7, feed_forward=True, damping={"max_px_rad": 30.0, "threshold_px_rad": 40.0})
    c = law.config
    expected = pinv_apply(J, 0.7 * (f_star - f) - d_hat, c.rcond, c.damping)
    np.testing.assert_allclose(law.command(moving), expected, rtol=1e-12)
    assert not np.allclose(expected, pinv_apply(J, 0.7 * (f_star - f) - d_hat, c.rcond), rtol=1e-3)  # damped
    plain = Proportional.from_options(gain=0.7, damping=c.damping.model_dump()).command(moving)  # type: ignore[union-attr]
    np.testing.assert_allclose(plain, 0.7 * pinv_apply(J, f_star - f, c.rcond, c.damping), rtol=1e-12)  # d_hat unused
    static = ControlInput(f, f_star, JacobianEstimate(J, 0.0, 0), JOINTS, np.full(6, 1e9), RANGE, 0.02)
    np.testing.assert_allclose(law.command(static), plain, rtol=1e-12)  # no d_hat: the plain law
