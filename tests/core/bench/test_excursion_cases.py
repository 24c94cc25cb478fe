"""The excursion metrics' other cases, each with a known answer: rotations at 0 and near 180 deg,
which features a record is judged on (truth where every row has it, the measured ones otherwise),
a point never seen, one-sided and missing limits, a target that moves."""

from __future__ import annotations

import math

import numpy as np
import pytest

from uvs_core.bench import excursion
from uvs_core.bench.excursion import (
    camera_excursions,
    camera_in_target,
    excursion_metrics,
    feature_excursion_px,
    joint_limit_margin_rad,
    segment_distance,
)


def rot(axis, angle):
    c, s = math.cos(angle), math.sin(angle)
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    R = np.eye(3)
    R[i, i], R[i, j], R[j, i], R[j, j] = c, -s, s, c
    return R


def pose(R=None, t=(0.0, 0.0, 0.0)):
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = np.eye(3) if R is None else R, t
    return T


@pytest.mark.parametrize("axis, angle", [(0, 0.0), (2, 1e-13), (0, 0.3), (1, 2.0), (2, math.pi - 1e-7), (1, math.pi),
                                         (0, 3.0)])
def test_the_rotation_log_and_exp_undo_each_other(axis, angle):
    R = rot(axis, angle)
    w = excursion._rotation_log(R)
    assert np.linalg.norm(w) == pytest.approx(angle, abs=1e-9)
    if angle > 1e-12:
        assert abs(w[axis]) == pytest.approx(angle, abs=1e-9)  # about the rotation's own axis
    np.testing.assert_allclose(excursion._rotation_exp(w), R, atol=1e-9)


def test_matrices_whose_trace_rounds_past_its_range_are_no_turn_and_a_half_turn():
    np.testing.assert_array_equal(excursion._rotation_log(np.eye(3) * (1 + 1e-12)), np.zeros(3))
    np.testing.assert_allclose(excursion._rotation_log(np.diag([-1.0 - 1e-12, -1.0, 1.0])), [0.0, 0.0, math.pi])
    np.testing.assert_array_equal(excursion._rotation_exp(np.zeros(3)), np.eye(3))


def test_a_half_turn_along_its_geodesic_has_no_rotation_excursion_and_off_it_its_tilt():
    goal = pose(rot(2, math.pi))
    along = np.array([pose(rot(2, a)) for a in np.linspace(0, math.pi, 7)])
    assert camera_excursions(along, goal)[1] == pytest.approx(0.0, abs=0.6)
    tilted = np.array([pose(), pose(rot(2, math.pi / 2) @ rot(0, math.radians(30))), goal])
    assert camera_excursions(tilted, goal)[1] == pytest.approx(30.0, abs=0.6)
    translation, _ = camera_excursions(np.array([pose(t=(0, 0, 0)), pose(t=(0, 3, 4)), pose(t=(0, 0, 0))]),
                                       pose(t=(0, 0, 0)))
    assert translation == pytest.approx(5.0)  # a start-goal segment of no length: the distance from it


def test_segment_distances_clamp_at_both_ends_and_a_point_segment_is_a_point():
    a, b = np.array([0.0, 0.0]), np.array([4.0, 0.0])
    d = segment_distance(np.array([[-3.0, 4.0], [2.0, -1.0], [7.0, 4.0]]), a, b)
    np.testing.assert_allclose(d, [5.0, 1.0, 5.0])
    np.testing.assert_allclose(segment_distance(np.array([[3.0, 4.0]]), a, a), [5.0])


def test_features_never_seen_count_for_nothing_and_the_worst_point_counts():
    nan = math.nan
    f = np.array([[0, 0, nan, nan, 0, 0], [1, 1, nan, nan, 5, 2], [2, 0, nan, nan, 10, 0.0]])
    assert feature_excursion_px(f, np.array([2, 0, 9, 9, 10, 0.0])) == pytest.approx(2.0)
    assert feature_excursion_px(np.zeros((0, 4)), np.zeros(4)) is None
    assert feature_excursion_px(np.array([[nan, nan]]), np.zeros(2)) == 0.0


def test_limits_on_one_side_none_at_all_or_no_joints():
    q = np.array([[0.5, 3.0], [-0.2, 9.0]])
    assert joint_limit_margin_rad(q, [[None, 1.0], [None, None]]) == pytest.approx(0.5)
    assert joint_limit_margin_rad(q, [[-1.0, None], [2.5, None]]) == pytest.approx(0.5)
    assert joint_limit_margin_rad(q, [[None, None], [None, None]]) is None
    assert joint_limit_margin_rad(np.zeros((0, 2)), [[-1, 1], [-1, 1]]) is None
    assert joint_limit_margin_rad(np.array([[1.25]]), [[-1.0, 1.0]]) == pytest.approx(-0.25)  # past it


def truth(f, cam2world=None, target=None):
    found = {"f": f, "cam2world": (np.eye(4) if cam2world is None else cam2world).tolist()}
    if target is not None:
        found["target2world"] = target.tolist()
    return found


LIMITS = {"safety_limits": {"position_rad": [[-2.0, 2.0]]}}


def test_with_truth_on_every_row_the_true_features_and_camera_are_judged():
    # the measured point bulges 3 px, the true one moves straight; the camera detours 0.1 m
    rows = [{"q": [0.0], "f": [0, 0], "truth": truth([0, 0], pose(t=(0, 0, 0)))},
            {"q": [0.5], "f": [5, 3], "truth": truth([5, 0], pose(t=(0.1, 0, 0.5)))},
            {"q": [1.0], "f": [10, 0], "truth": truth([10, 0], pose(t=(0, 0, 1.0)))}]
    goal = {"f_star": [10, 0], "truth": truth([10, 0], pose(t=(0, 0, 1.0)))}
    out = excursion_metrics(rows, goal, LIMITS)
    assert out["feature_excursion_px"] == pytest.approx(0.0)
    assert out["camera_translation_excursion_m"] == pytest.approx(0.1)
    assert out["camera_rotation_excursion_deg"] == pytest.approx(0.0, abs=1e-6)
    assert out["joint_limit_margin_rad"] == pytest.approx(1.0)
    # a row without truth: the measured features, no camera metrics
    partial = [rows[0], {k: v for k, v in rows[1].items() if k != "truth"}, rows[2]]
    out = excursion_metrics(partial, goal, LIMITS)
    assert out["feature_excursion_px"] == pytest.approx(3.0)
    assert out["camera_translation_excursion_m"] is None and out["camera_rotation_excursion_deg"] is None
    # a goal without truth: the same
    out = excursion_metrics(rows, {"f_star": [10, 0]}, LIMITS)
    assert out["feature_excursion_px"] == pytest.approx(3.0) and out["camera_translation_excursion_m"] is None


def test_a_record_with_nothing_to_judge():
    assert excursion_metrics([], {"f_star": [1, 2]}, LIMITS) == {
        "feature_excursion_px": None, "camera_translation_excursion_m": None, "camera_rotation_excursion_deg": None,
        "joint_limit_margin_rad": None}
    rows = [{"q": [0.0], "f": [0, 0]}]
    out = excursion_metrics(rows, {}, {})
    assert out["feature_excursion_px"] is None and out["joint_limit_margin_rad"] is None
    assert excursion_metrics(rows, {"f_star": [0, 0]}, {"safety_limits": None})["joint_limit_margin_rad"] is None


def test_the_camera_in_a_moving_targets_frame():
    target = pose(rot(2, 0.5), t=(1.0, 2.0, 0.0))
    camera = pose(rot(0, 0.2), t=(0.0, 0.0, 3.0))
    np.testing.assert_allclose(camera_in_target(truth([0, 0], camera, target)), np.linalg.inv(target) @ camera,
                               atol=1e-12)
    np.testing.assert_array_equal(camera_in_target(truth([0, 0], camera)), camera)
