import math

import numpy as np
import pytest

from uvs_core.config.model import ImagePathConfig
from uvs_core.runtime.image_path import ImagePath, similarity

SQUARE = np.array([[260, 180], [260, 300], [380, 300], [380, 180]], float)


def transformed(points, angle, scale=1.0, shift=(0.0, 0.0)):
    c = points.mean(axis=0)
    R = np.array([[math.cos(angle), -math.sin(angle)], [math.sin(angle), math.cos(angle)]])
    return ((points - c) @ R.T * scale + c + shift).ravel()


def test_similarity_recovers_the_rotation_and_scale_about_the_centroids():
    theta, scale = similarity(SQUARE.ravel(), transformed(SQUARE, 2.5, 0.8, (10, -5)))
    assert (theta, scale) == (pytest.approx(2.5), pytest.approx(0.8))


def test_a_150_deg_rotation_is_split_into_goals_at_most_30_deg_apart_ending_at_the_goal():
    f_star = SQUARE.ravel()
    f0 = transformed(SQUARE, math.radians(150), 1.25, (20, 10))
    path = ImagePath(f0, f_star, ImagePathConfig(max_rotation_deg=30, switch_px=5))
    assert len(path.goals) == 5
    np.testing.assert_array_equal(path.goals[-1], f_star)
    previous = f0
    for goal in path.goals:
        step, _ = similarity(previous, goal)
        assert abs(step) == pytest.approx(math.radians(30))
        previous = goal


def test_the_goal_moves_on_once_the_features_are_within_switch_px_and_stops_at_the_last():
    f_star = SQUARE.ravel()
    path = ImagePath(transformed(SQUARE, math.radians(90)), f_star, ImagePathConfig(max_rotation_deg=30, switch_px=5))
    assert path.index == 0
    assert np.array_equal(path.goal_for(path.goals[0] + 10.0), path.goals[0])  # 20 px off: stay
    assert np.array_equal(path.goal_for(path.goals[0] + 1.0), path.goals[1])
    path.goal_for(path.goals[1])
    assert np.array_equal(path.goal_for(f_star), f_star) and path.index == 2


def test_a_small_rotation_is_one_goal_the_goal_itself():
    path = ImagePath(transformed(SQUARE, 0.2), SQUARE.ravel(), ImagePathConfig())
    assert len(path.goals) == 1
