"""Excursion metrics on synthetic records with known answers."""

import math

import numpy as np
import pytest

from uvs_core.bench.excursion import (
    camera_excursions,
    excursion_metrics,
    feature_excursion_px,
    joint_limit_margin_rad,
    segment_distance,
)


def rot_z(angle):
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


def pose(R=None, t=(0, 0, 0)):
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = np.eye(3) if R is None else R, t
    return T


def test_segment_distance_clamps_to_the_ends():
    d = segment_distance(np.array([[0.5, 2.0], [-3.0, 4.0], [1.0, 0.0]]), np.zeros(2), np.array([1.0, 0.0]))
    assert d == pytest.approx([2.0, 5.0, 0.0])


def test_feature_excursion_is_the_largest_sideways_bulge_of_any_point():
    # point 1 goes (0,0) -> (10,0) through (5,3); point 2 moves straight; a lost sample is ignored
    f = np.array([[0, 0, 100, 100], [5, 3, 100, 105], [np.nan, np.nan, 100, 110], [10, 0, 100, 120.0]])
    assert feature_excursion_px(f, np.array([10, 0, 100, 120.0])) == pytest.approx(3.0)


def test_a_straight_camera_path_has_no_excursion_and_a_detour_has_its_offset():
    goal = pose(t=(0, 0, 1.0))
    straight = np.array([pose(t=(0, 0, z)) for z in (0.0, 0.5, 1.0)])
    assert camera_excursions(straight, goal) == pytest.approx((0.0, 0.0), abs=1e-12)
    detour = np.array([pose(), pose(t=(0.2, 0, 0.5)), goal])
    assert camera_excursions(detour, goal)[0] == pytest.approx(0.2)


def test_rotation_excursion_is_zero_along_the_geodesic_and_the_tilt_off_it():
    goal = pose(rot_z(math.radians(90)))
    along = np.array([pose(rot_z(math.radians(a))) for a in (0, 30, 60, 90)])
    assert camera_excursions(along, goal)[1] == pytest.approx(0.0, abs=0.5)
    tilt = math.radians(20)
    off = pose(rot_z(math.radians(45)) @ np.array([[1, 0, 0], [0, math.cos(tilt), -math.sin(tilt)],
                                                   [0, math.sin(tilt), math.cos(tilt)]]))
    assert camera_excursions(np.array([pose(), off, goal]), goal)[1] == pytest.approx(20.0, abs=0.5)


def test_joint_limit_margin_skips_unbounded_joints():
    q = np.array([[0.0, 5.0], [0.9, -2.0]])
    assert joint_limit_margin_rad(q, [[-1.0, 1.0], [None, None]]) == pytest.approx(0.1)
    assert joint_limit_margin_rad(q, None) is None


def test_a_moving_target_is_judged_in_its_own_frame():
    """Eye-to-hand: the camera stands still and the target moves straight away from it; in the
    target's frame the camera moves straight, so the excursion is nil."""
    rows = [{"q": [0.0], "f": [0, 0], "truth": {"cam2world": np.eye(4), "f": [0, 0], "target2world": pose(t=(0, 0, z))}}
            for z in (1.0, 1.5, 2.0)]
    goal = {"f_star": [0, 0], "truth": {"cam2world": np.eye(4), "f": [0, 0], "target2world": pose(t=(0, 0, 2.0))}}
    out = excursion_metrics(rows, goal, {"safety_limits": {"position_rad": [[-1, 1]]}})
    assert out["camera_translation_excursion_m"] == pytest.approx(0.0)
    assert out["joint_limit_margin_rad"] == pytest.approx(1.0)
