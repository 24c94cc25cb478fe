"""The levers around the estimator: excitation dither, outlier gate, injected feature outliers,
and the proportional law's goal/mean Jacobian, adaptive gain and damped least squares."""

import dataclasses

import numpy as np
import pytest

from uvs_core.config.model import ExcitationConfig, FaultsConfig, OutlierFaults
from uvs_core.faults.feature_outliers import FeatureFaults
from uvs_core.records import ControlInput, Features, JacobianEstimate, JointState
from uvs_core.runtime.excitation import Excitation
from uvs_core.runtime.outlier_gate import MAX_REJECTED, OutlierGate
from uvs_core.runtime.servo import FeatureSample
from uvs_plugins.proportional import AdaptiveGain, Damping, KeepInView, Proportional

DT = 0.02


def dithered(u, amplitude=0.5, period_s=0.08, error_px=100.0, steps=4, seed=0, fade=5.0):
    excitation = Excitation(ExcitationConfig(amplitude=amplitude, period_s=period_s, fade_below_px=fade),
                            np.random.default_rng(seed))
    return np.array([excitation.apply(u, error_px, k * DT) for k in range(steps)])


class TestExcitation:
    def test_the_dither_is_at_right_angles_with_the_set_speed_and_returns_over_a_period(self):
        u = np.array([0.3, -0.1, 0.2, 0.0, 0.1, -0.2])
        commands = dithered(u, steps=8)
        d = commands - u
        np.testing.assert_allclose(d @ u, 0.0, atol=1e-12)                      # at right angles to u
        np.testing.assert_allclose(np.linalg.norm(d, axis=1), 0.5 * np.linalg.norm(u))  # 0.5 ||u||
        np.testing.assert_allclose(d[:4].sum(axis=0), 0.0, atol=1e-12)          # out and back in one period
        np.testing.assert_allclose(d[0], d[1]), np.testing.assert_allclose(d[2], -d[0])
        assert not np.allclose(d[4], d[0])                                      # a new direction each period

    def test_it_fades_near_the_goal_and_is_fixed_by_its_seed(self):
        u = np.array([0.3, -0.1, 0.2, 0.0, 0.1, -0.2])
        near = dithered(u, error_px=1.0, fade=5.0)[0] - u
        np.testing.assert_allclose(np.linalg.norm(near), 0.5 * np.linalg.norm(u) * 1.0 / 5.0)
        np.testing.assert_array_equal(dithered(u, seed=3), dithered(u, seed=3))
        assert not np.allclose(dithered(u, seed=3), dithered(u, seed=4))
        np.testing.assert_array_equal(dithered(np.zeros(6)), np.zeros((4, 6)))   # no motion, no dither

    def test_a_one_frame_spike_of_u_does_not_set_the_speed(self):
        excitation = Excitation(ExcitationConfig(amplitude=0.5, period_s=0.08), np.random.default_rng(0))
        u = np.full(6, 0.1)
        for k in range(8):
            excitation.apply(u, 100.0, k * DT)
        excitation.apply(100 * u, 100.0, 8 * DT - 0.001)  # a spike just before the period starts
        spiked = excitation.apply(u, 100.0, 8 * DT) - u
        assert np.linalg.norm(spiked) < 0.5 * 30 * np.linalg.norm(u)  # low-passed, not 100x


def sample(points, q, valid=None, t=0.0):
    points = np.asarray(points, float)
    valid = np.ones(len(points), bool) if valid is None else np.asarray(valid)
    return FeatureSample(Features(points.ravel(), valid, t, 0), JointState(np.asarray(q, float), np.zeros(2), t, 0))


class TestOutlierGate:
    J = JacobianEstimate(np.array([[100.0, 0.0], [0.0, 100.0], [100.0, 0.0], [0.0, 100.0]]), 0.0, 0)

    def test_motion_the_jacobian_predicts_passes_and_a_jump_is_gated(self):
        gate = OutlierGate(gate_px=3.0, motion_ratio=0.5)
        assert gate.check(sample([[10, 10], [50, 10]], [0, 0]), self.J).features.all_valid
        moved = gate.check(sample([[20, 15], [60, 15]], [0.1, 0.05]), self.J)  # J dq = (10, 5) per point
        assert moved.features.all_valid
        jumped = gate.check(sample([[40, 15], [60, 15]], [0.1, 0.05]), self.J)  # point 1 20 px off
        assert jumped.features.valid.tolist() == [False, True]
        assert "point 1 jumped 20.0 px" in jumped.features.lost_reason
        assert gate.rejected == 1

    def test_a_point_that_stays_away_is_accepted_after_a_few_frames(self):
        gate = OutlierGate(gate_px=3.0, motion_ratio=0.5)
        gate.check(sample([[10, 10], [50, 10]], [0, 0]), self.J)
        results = [gate.check(sample([[30, 10], [50, 10]], [0, 0]), self.J).features.all_valid for _ in range(4)]
        assert results == [False] * MAX_REJECTED + [True, True]


class TestFeatureFaults:
    def test_rate_one_displaces_exactly_one_point_within_the_range_and_rate_zero_none(self):
        features = Features(np.arange(8.0), np.ones(4, bool), 0.0, 0)
        faults = FeatureFaults(FaultsConfig(feature_outliers=OutlierFaults(rate=1.0, min_px=5, max_px=20)),
                               np.random.default_rng(1))
        for _ in range(20):
            moved = np.linalg.norm((faults.apply(features).f - features.f).reshape(4, 2), axis=1)
            assert np.sum(moved > 0) == 1 and 5 - 1e-9 <= moved.max() <= 20 + 1e-9
        assert faults.injected == 20
        off = FeatureFaults(FaultsConfig(), np.random.default_rng(1))
        assert not off.active and off.apply(features) is features

    def test_the_range_must_be_ordered(self):
        with pytest.raises(ValueError, match="max_px"):
            OutlierFaults(rate=0.1, min_px=10, max_px=5)


def control_input(J, J_star=None, error=None):
    rng = np.random.default_rng(2)
    f_star = rng.uniform(100, 400, 8)
    e = rng.normal(0, 10, 8) if error is None else error
    return ControlInput(f_star - e, f_star, JacobianEstimate(J, 0.0, 0), JointState(np.zeros(6), np.zeros(6), 0.0, 0),
                        np.full(6, 1e9), np.tile([-3.0, 3.0], (6, 1)), DT, J_star)


class TestProportionalLevers:
    J = np.random.default_rng(0).normal(0, 200, (8, 6))
    J_star = np.random.default_rng(1).normal(0, 200, (8, 6))

    def test_goal_and_mean_jacobians_are_the_ones_inverted(self):
        inputs = control_input(self.J, self.J_star)
        for choice, J in (("estimate", self.J), ("goal", self.J_star), ("mean", (self.J + self.J_star) / 2)):
            law = Proportional.from_options(gain=0.5, jacobian=choice)
            np.testing.assert_allclose(law.command(inputs), 0.5 * np.linalg.pinv(J) @ inputs.error, rtol=1e-9)
            assert law.uses_goal_jacobian == (choice != "estimate")
        far, near = control_input(self.J, self.J_star, error=np.full(8, 10.0)), control_input(self.J, self.J_star,
                                                                                               error=np.full(8, 0.5))
        blend = Proportional.from_options(gain=0.5, jacobian="blend", blend_px=10.0)
        np.testing.assert_allclose(blend.command(far), 0.5 * np.linalg.pinv((self.J + self.J_star) / 2) @ far.error)
        w = 0.5 * np.linalg.norm(near.error) / 10.0  # ||e|| = 1.41 px: J* + 0.0707 (J_hat - J*)
        np.testing.assert_allclose(blend.command(near),
                                   0.5 * np.linalg.pinv(self.J_star + w * (self.J - self.J_star)) @ near.error)
        with pytest.raises(ValueError, match="needs the goal Jacobian"):
            Proportional.from_options(jacobian="mean").command(control_input(self.J))

    def test_blend_mismatch_trusts_j_star_near_the_goal_only_where_j_hat_agrees_with_it(self):
        """The weight of J_hat: the error's (1/2 far, falling near the goal) or, larger, the
        mismatch ||J_hat - J*|| / ||J*|| over twice blend_mismatch, up to 1 (J_hat alone)."""
        near = np.full(8, 0.5)  # ||e|| = 1.41 px: the error's weight 0.0707
        law = Proportional.from_options(gain=0.5, jacobian="blend", blend_px=10.0, blend_mismatch=0.2)

        def commanded(J_hat, error=near):
            return law.command(control_input(J_hat, self.J_star, error=error))

        def inverting(J, error=near):
            return 0.5 * np.linalg.pinv(J) @ error

        agrees = self.J_star * 1.01  # mismatch 0.01: weight 0.025 < the error's
        w = 0.5 * np.linalg.norm(near) / 10.0
        np.testing.assert_allclose(commanded(agrees), inverting(self.J_star + w * (agrees - self.J_star)), rtol=1e-9)
        partly = self.J_star * 1.2  # mismatch 0.2: weight 0.5
        np.testing.assert_allclose(commanded(partly), inverting(self.J_star + 0.5 * (partly - self.J_star)),
                                   rtol=1e-9)
        other = self.J_star * 1.4  # mismatch 0.4 = 2 x blend_mismatch: J_hat alone
        np.testing.assert_allclose(commanded(other), inverting(other), rtol=1e-9)
        np.testing.assert_allclose(commanded(self.J_star * 3.0), inverting(self.J_star * 3.0), rtol=1e-9)
        far = np.full(8, 10.0)  # the error's weight 1/2 wins over a mismatch of 0.01
        np.testing.assert_allclose(commanded(agrees, far), inverting((agrees + self.J_star) / 2, far), rtol=1e-9)
        with pytest.raises(ValueError, match="blend_mismatch applies to jacobian: blend only \\(jacobian is 'mean'\\)"):
            Proportional.from_options(gain=0.5, jacobian="mean", blend_mismatch=0.2)

    def test_the_trust_region_caps_the_error_the_law_acts_on(self):
        error = np.zeros(8)
        error[:2] = [300.0, 400.0]  # ||e|| = 500 px
        capped = Proportional.from_options(gain=0.5, max_error_px=100.0).command(control_input(self.J, error=error))
        np.testing.assert_allclose(capped, 0.5 * np.linalg.pinv(self.J) @ (error / 5))
        small = control_input(self.J, error=error / 10)  # 50 px: inside the cap
        np.testing.assert_allclose(Proportional.from_options(gain=0.5, max_error_px=100.0).command(small),
                                   0.5 * np.linalg.pinv(self.J) @ small.error)

    def test_the_adaptive_gain_is_visps_formula(self):
        gain = AdaptiveGain(gain_at_zero=2.0, gain_at_infinity=0.5, slope_at_zero=0.1)
        assert gain.at(0.0) == pytest.approx(2.0) and gain.at(1e6) == pytest.approx(0.5)
        # lambda(x) = (l0 - linf) exp(-l0' x / (l0 - linf)) + linf at x = 15: 1.5 exp(-1) + 0.5
        assert gain.at(15.0) == pytest.approx(1.5 * np.exp(-1.0) + 0.5)
        error = np.zeros(8)
        error[3] = -15.0  # ||e||_inf = 15 px
        gains = {"gain_at_zero": 2.0, "gain_at_infinity": 0.5, "slope_at_zero": 0.1}
        law = Proportional.from_options(adaptive_gain=gains)
        inputs = control_input(self.J, error=error)
        np.testing.assert_allclose(law.command(inputs), gain.at(15.0) * np.linalg.pinv(self.J) @ error, rtol=1e-9)

    def test_mean_is_the_mean_at_any_error_unlike_blend_near_the_goal(self):
        near = control_input(self.J, self.J_star, error=np.full(8, 0.5))  # ||e|| = 1.4 px < blend_px
        mean = Proportional.from_options(gain=0.5, jacobian="mean", blend_px=10.0)
        np.testing.assert_allclose(mean.command(near),
                                   0.5 * np.linalg.pinv((self.J + self.J_star) / 2) @ near.error, rtol=1e-9)

    def test_the_trust_region_below_one_pixel_and_at_zero_error(self):
        error = np.zeros(8)
        error[:2] = [0.3, 0.4]  # ||e|| = 0.5 px, capped to 0.25 px
        law = Proportional.from_options(gain=0.5, max_error_px=0.25)
        np.testing.assert_allclose(law.command(control_input(self.J, error=error)),
                                   0.5 * np.linalg.pinv(self.J) @ (error / 2), rtol=1e-9)
        # at the goal the step is zero, not a division by a zero norm
        np.testing.assert_array_equal(law.command(control_input(self.J, error=np.zeros(8))), np.zeros(6))

    def test_the_adaptive_gain_below_one_pixel_and_with_a_span_of_one(self):
        # ||e||_inf = 0.5 px: the gain is lambda(0.5), not lambda of a floor at 1 px
        error = np.zeros(8)
        error[3] = 0.5
        law = Proportional.from_options(adaptive_gain={"gain_at_zero": 2.0, "gain_at_infinity": 0.5,
                                                       "slope_at_zero": 1.0})
        expected_gain = 1.5 * np.exp(-1.0 * 0.5 / 1.5) + 0.5
        np.testing.assert_allclose(law.command(control_input(self.J, error=error)),
                                   expected_gain * np.linalg.pinv(self.J) @ error, rtol=1e-9)
        # l0 - linf = 1: still the formula (only l0 == linf is the constant gain)
        gain = AdaptiveGain(gain_at_zero=1.5, gain_at_infinity=0.5, slope_at_zero=0.1)
        assert gain.at(10.0) == pytest.approx(np.exp(-1.0) + 0.5)
        assert AdaptiveGain(gain_at_zero=0.7, gain_at_infinity=0.7).at(100.0) == 0.7

    def test_damped_least_squares_is_the_pseudo_inverse_above_the_threshold_and_damps_below(self):
        U, _, Vt = np.linalg.svd(self.J, full_matrices=False)
        J = U @ np.diag([300.0, 200, 100, 50, 30, 5]) @ Vt  # smallest singular value 5 px/rad
        inputs = control_input(J)
        plain = Proportional.from_options(gain=1.0).command(inputs)
        above = Proportional.from_options(gain=1.0, damping={"max_px_rad": 10.0, "threshold_px_rad": 4.0})
        np.testing.assert_allclose(above.command(inputs), plain, rtol=1e-9)
        damped = Proportional.from_options(gain=1.0, damping={"max_px_rad": 10.0, "threshold_px_rad": 20.0})
        mu2 = Damping(max_px_rad=10.0, threshold_px_rad=20.0).mu2(5.0)
        assert mu2 == pytest.approx(100.0 * (1 - 0.25**2))
        # u = J^T (J J^T + mu^2 I)^-1 e, on the range of J
        expected = J.T @ np.linalg.solve(J @ J.T + mu2 * np.eye(8), inputs.error)
        np.testing.assert_allclose(damped.command(inputs), expected, rtol=1e-6)
        assert np.linalg.norm(damped.command(inputs)) < np.linalg.norm(plain)


class TestKeepInView:
    """keep_in_view: J_hat alone for a command that would take a dot near the image border."""

    J = np.random.default_rng(0).normal(0, 200, (8, 6))
    J_star = np.random.default_rng(1).normal(0, 200, (8, 6))
    SIZE = (640, 480)

    def test_a_dot_threatened_is_one_moved_nearer_the_border_than_the_margin_now_and_its_goal(self):
        view = KeepInView(margin_px=40.0)
        f, goal = np.array([320.0, 450.0] * 4), np.array([320.0, 240.0] * 4)  # 30 px above the bottom

        def threatened(dv, goal=goal, f=f):
            return view.threatened(f, goal, np.array([0.0, dv] * 4), self.SIZE)

        assert threatened(5.0)  # to 25 px: nearer than now (30) and than the margin
        assert not threatened(-5.0)  # inward
        assert not view.threatened(f - np.array([0.0, 150.0] * 4), goal, np.array([0.0, 100.0] * 4), self.SIZE)  # 80 px
        near_goal = np.array([320.0, 470.0] * 4)  # a goal 10 px from the border: a dot may come that near it
        assert not threatened(5.0, goal=near_goal) and threatened(25.0, goal=near_goal)
        assert threatened(5.0, goal=np.array([10.0, 240.0] * 4))  # a goal near the left: the bottom margin holds
        # every border: left, right, top, each only when the dot moves toward it
        for point, motion in (((20.0, 240.0), (-5.0, 0.0)), ((620.0, 240.0), (5.0, 0.0)), ((320.0, 20.0), (0.0, -5.0))):
            assert view.threatened(np.array(point * 4), goal, np.array(motion * 4), self.SIZE)
            assert not view.threatened(np.array(point * 4), goal, -np.array(motion * 4), self.SIZE)
        assert not view.threatened(np.array([320.0, 240.0] * 4), goal, np.zeros(8), self.SIZE)
        assert not threatened(0.0)  # at rest 30 px from the border: no nearer than now
        assert not threatened(5.0, f=np.array([320.0, 435.0] * 4))  # to 40 px, the margin: not within it
        assert threatened(5.0, f=np.array([320.0, 435.01] * 4))

    def inputs(self, f, f_star, image_size):
        return ControlInput(f, f_star, JacobianEstimate(self.J, 0.0, 0), JointState(np.zeros(6), np.zeros(6), 0.0, 0),
                            np.full(6, 1e9), np.tile([-3.0, 3.0], (6, 1)), DT, self.J_star, image_size)

    def test_a_threatening_command_is_replaced_by_j_hats_and_any_other_is_left_as_it_is(self):
        law = Proportional.from_options(gain=0.5, jacobian="blend", keep_in_view={"margin_px": 40.0, "horizon_s": 0.5})
        f_star = np.array([200.0, 150.0, 200.0, 330.0, 440.0, 330.0, 440.0, 150.0])
        f = f_star + np.random.default_rng(3).normal(0, 60, 8)  # far: the mean (J_hat + J*) / 2
        mean_u = 0.5 * np.linalg.pinv((self.J + self.J_star) / 2) @ (f_star - f)
        hat_u = 0.5 * np.linalg.pinv(self.J) @ (f_star - f)
        roomy = (10_000, 10_000)  # every dot thousands of px from the border
        np.testing.assert_allclose(law.command(self.inputs(f, f_star, roomy)), mean_u, rtol=1e-9)
        np.testing.assert_allclose(law.command(self.inputs(f, f_star, None)), mean_u, rtol=1e-9)  # size unknown
        # the right border put 10 px past where the mean's command takes the dot moving right the most
        motion = (0.5 * self.J @ mean_u).reshape(-1, 2)
        k = int(np.argmax(motion[:, 0]))
        assert motion[k, 0] > 0
        width = int(np.ceil(f[2 * k] + motion[k, 0])) + 10
        assert np.all(f_star.reshape(-1, 2)[:, 0] < width - 40) and np.all(f.reshape(-1, 2)[:, 0] < width)
        np.testing.assert_allclose(law.command(self.inputs(f, f_star, (width, 10_000))), hat_u, rtol=1e-9)

    def test_a_moving_targets_own_image_motion_is_part_of_the_prediction(self):
        law = Proportional.from_options(gain=0.5, jacobian="blend", keep_in_view={"margin_px": 40.0, "horizon_s": 0.5})
        f_star = np.array([200.0, 150.0, 200.0, 330.0, 440.0, 330.0, 440.0, 150.0])
        f = f_star + np.random.default_rng(3).normal(0, 60, 8)
        mean_u = 0.5 * np.linalg.pinv((self.J + self.J_star) / 2) @ (f_star - f)
        width = int(np.ceil(f[::2].max())) + 10  # 10 px right of the rightmost dot
        motion = (0.5 * self.J @ mean_u).reshape(-1, 2)[:, 0]
        d_hat = np.zeros(8)
        d_hat[::2] = -2 * np.maximum(motion, 0) / 0.5 - 10.0  # the target drifts left: no dot moves right
        inputs = ControlInput(f, f_star, JacobianEstimate(self.J, 0.0, 0, target_velocity=d_hat),
                              JointState(np.zeros(6), np.zeros(6), 0.0, 0), np.full(6, 1e9),
                              np.tile([-3.0, 3.0], (6, 1)), DT, self.J_star, (width, 10_000))
        without_d = dataclasses.replace(inputs, estimate=JacobianEstimate(self.J, 0.0, 0))
        assert np.any(f[::2] + 0.5 * (self.J @ mean_u)[::2] > width - 10)  # J u alone: a dot nears the right border
        np.testing.assert_allclose(law.command(without_d), 0.5 * np.linalg.pinv(self.J) @ (f_star - f), rtol=1e-9)
        np.testing.assert_allclose(law.command(inputs), mean_u, rtol=1e-9)  # with d: every dot moves left

    def test_with_the_estimate_alone_it_changes_nothing(self):
        f_star = np.array([200.0, 150.0, 200.0, 330.0, 440.0, 330.0, 440.0, 150.0])
        f = f_star + np.random.default_rng(3).normal(0, 60, 8)
        for size in ((10_000, 10_000), (int(f[::2].max()) + 1, int(f[1::2].max()) + 1)):  # roomy, tight
            law = Proportional.from_options(gain=0.5, keep_in_view={"margin_px": 40.0})
            np.testing.assert_array_equal(law.command(self.inputs(f, f_star, size)),
                                          Proportional.from_options(gain=0.5).command(self.inputs(f, f_star, size)))

