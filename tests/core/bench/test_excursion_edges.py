"""The excursion metrics' edges the other excursion tests leave out: the rotation helpers at their
exact thresholds, a turn either way about one axis, cosines rounding just outside [-1, 1], and
records read back from JSON, where a value that was not finite (a lost point, a pose or joint
reading gone NaN) is null: it must read as NaN and count for nothing, not break the metric."""

from __future__ import annotations

import math

import numpy as np
import pytest
from test_excursion_cases import pose, rot, truth

from uvs_core.bench import excursion
from uvs_core.bench.excursion import camera_excursions, camera_in_target, excursion_metrics


def test_the_rotation_helpers_at_their_thresholds():
    """The identity's log is the zero 3-vector; a rotation vector of norm exactly 1e-12 (the
    threshold, not below it) is still turned by Rodrigues' formula, not taken for the identity,
    and its log is not taken for the identity either."""
    np.testing.assert_array_equal(excursion._rotation_log(np.eye(3)), np.zeros(3))
    R = excursion._rotation_exp(np.array([1e-12, 0.0, 0.0]))
    assert R[2, 1] == 1e-12 and R[1, 2] == -1e-12  # sin(1e-12) K; 1 - cos(1e-12) is 0 in floats
    np.testing.assert_array_equal(excursion._rotation_log(R), [1e-12, 0.0, 0.0])  # and log reads it back


@pytest.mark.parametrize("degrees", [150.0, -150.0])
def test_a_turn_of_150_degrees_either_way_along_its_geodesic_has_no_excursion(degrees):
    """Both turns have the same symmetric part R + R^T: only the skew part tells them apart, so the
    axis must come from it below the near-half-turn band, whichever way the camera turns."""
    goal = pose(rot(2, math.radians(degrees)))
    along = np.array([pose(rot(2, math.radians(degrees * s))) for s in (0.0, 0.25, 0.5, 0.75, 1.0)])
    assert camera_excursions(along, goal)[1] == pytest.approx(0.0, abs=0.5)
    np.testing.assert_allclose(excursion._rotation_log(goal[:3, :3]), [0.0, 0.0, math.radians(degrees)], atol=1e-12)


def test_cosines_rounding_just_outside_their_range_are_clipped_in_the_rotation_excursion():
    """A pose whose matrix rounds a hair off orthonormal: on the path (trace just above 3) it is
    0 deg off it, half a turn from it (trace just below -1) 180 deg, never NaN."""
    goal = pose()  # start and goal the same: every geodesic point is the identity
    on = np.array([pose(), pose(np.eye(3) * (1 + 1e-12)), goal])
    assert camera_excursions(on, goal)[1] == 0.0
    half = np.array([pose(), pose(np.diag([-1.0 - 1e-12, -1.0, 1.0])), goal])
    assert camera_excursions(half, goal)[1] == pytest.approx(180.0)


def test_a_null_in_a_recorded_pose_reads_as_nan():
    """steps.jsonl holds null for a non-finite number: the camera's pose in the target's frame is
    then a float pose with NaN, whether the camera's or the target's pose has the null."""
    camera = pose(t=(0.0, 0.0, 1.0)).tolist()
    camera[2][3] = None
    alone = camera_in_target({"cam2world": camera})
    assert alone.dtype == float and math.isnan(alone[2, 3]) and alone[0, 0] == 1.0
    moving = camera_in_target({"cam2world": camera, "target2world": np.eye(4).tolist()})
    assert moving.dtype == float and np.isnan(moving).any()
    target = np.eye(4).tolist()
    target[0][3] = None
    seen = camera_in_target({"cam2world": pose(t=(0.0, 0.0, 1.0)).tolist(), "target2world": target})
    assert seen.dtype == float and np.isnan(seen).any()


LIMITS = {"safety_limits": {"position_rad": [[-2.0, 2.0]]}}


def test_a_point_lost_in_the_measured_features_counts_for_nothing():
    """Measured features as steps.jsonl has them: point 2 lost (null) on the middle row; point 1
    bulges 3 px off its straight path, point 2 moves straight where it is seen."""
    rows = [{"q": [0.0], "f": [0, 0, 50, 0]}, {"q": [0.5], "f": [5, 3, None, None]},
            {"q": [1.0], "f": [10, 0, 50, 10]}]
    out = excursion_metrics(rows, {"f_star": [10, 0, 50, 10]}, LIMITS)
    assert out["feature_excursion_px"] == pytest.approx(3.0)


def test_a_point_lost_in_the_true_features_counts_for_nothing():
    """With truth on every row the true features are judged: point 2 is null on the middle row
    (its projection not finite), point 1 bulges 2 px."""
    rows = [{"q": [0.0], "f": [0, 0, 0, 0], "truth": truth([0, 0, 50, 0])},
            {"q": [0.5], "f": [0, 0, 0, 0], "truth": truth([5, 2, None, None])},
            {"q": [1.0], "f": [0, 0, 0, 0], "truth": truth([10, 0, 50, 10])}]
    out = excursion_metrics(rows, {"f_star": [0, 0, 0, 0], "truth": truth([10, 0, 50, 10])}, LIMITS)
    assert out["feature_excursion_px"] == pytest.approx(2.0)


def test_a_point_without_a_goal_counts_for_nothing():
    """A goal (true or measured) with null for point 1: only point 2's 4 px bulge is judged."""
    truths = [truth([0, 0, 0, 0]), truth([9, 9, 5, 4]), truth([1, 1, 10, 0])]
    rows = [{"q": [0.0], "f": t["f"], "truth": t} for t in truths]
    assert excursion_metrics(rows, {"truth": truth([None, None, 10, 0])}, LIMITS)["feature_excursion_px"] == \
        pytest.approx(4.0)
    measured = [{"q": r["q"], "f": r["f"]} for r in rows]
    assert excursion_metrics(measured, {"f_star": [None, None, 10, 0]}, LIMITS)["feature_excursion_px"] == \
        pytest.approx(4.0)


def test_a_joint_reading_that_was_not_finite_counts_for_nothing():
    """q null on one row (no finite reading): the margin is the other rows' least, 2 - 1.5."""
    rows = [{"q": [0.0, 1.0], "f": [0, 0]}, {"q": [None, 1.5], "f": [0, 0]}, {"q": [1.2, None], "f": [0, 0]}]
    out = excursion_metrics(rows, {"f_star": [0, 0]}, {"safety_limits": {"position_rad": [[-2.0, 2.0]] * 2}})
    assert out["joint_limit_margin_rad"] == pytest.approx(0.5)


@pytest.mark.parametrize("axis", [[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0],
                                  [0.6, -0.8, 0.0], [-0.48, 0.6, -0.64]])
def test_a_turn_just_short_of_a_half_turn_keeps_its_direction(axis):
    """Within 1e-6 rad of pi the axis comes from the symmetric part, whose eigenvector has no sign:
    the skew part left decides it, so log gives back the turn, not the one the other way."""
    w = (math.pi - 5e-7) * np.array(axis)
    np.testing.assert_allclose(excursion._rotation_log(excursion._rotation_exp(w)), w, atol=1e-9)


@pytest.mark.parametrize("gap", [1e-5, 2e-6, 1.5e-6, 1.1e-6])
def test_the_rotation_log_just_outside_the_half_turn_band_keeps_its_precision(gap):
    """Just outside the band where the axis comes from the symmetric part, the angle from the
    trace alone (arccos) lost half its digits: 1e-3 rad off at pi - 1.5e-6. From atan2 of the skew
    part and the trace it stays within 1e-9."""
    rng = np.random.default_rng(3)
    for _ in range(50):
        axis = rng.normal(size=3)
        w = (math.pi - gap) * axis / np.linalg.norm(axis)
        np.testing.assert_allclose(excursion._rotation_log(excursion._rotation_exp(w)), w, atol=1e-9)
