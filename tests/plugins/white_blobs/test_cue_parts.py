"""white_blobs' labelling cue in detail: the counter-clockwise order keeping the chosen first
point first, the size rules (the small dots alike, dot 1 not too large for them, at any scale of
the masses), and which border blobs may be dots cut by the image edge."""

from __future__ import annotations

import numpy as np
import pytest

from uvs_plugins.white_blobs.centroid import Blob
from uvs_plugins.white_blobs.config import WhiteBlobsConfig
from uvs_plugins.white_blobs.cue import (
    MAX_CANDIDATES,
    ccw_order,
    could_be_clipped_dots,
    label_by_cue,
    pick_dots,
    size_problem,
    smallest_angle_gap_deg,
)

CONFIG = WhiteBlobsConfig()  # size_ratio_min 1.5, size_ratio_max 6


def test_the_order_starts_at_the_chosen_point_even_with_one_just_after_it():
    # on-screen angles (v down) about the centroid: 0, 30, 180 and 270 degrees
    points = np.array([[10.0, 0.0], [8.660254, -5.0], [-10.0, 0.0], [0.0, 10.0]]) + [50.0, 40.0]
    points -= points.mean(axis=0) - [50.0, 40.0]
    assert ccw_order(points, first=0).tolist()[0] == 0
    assert ccw_order(points, first=2).tolist() == [2, 3, 0, 1]


def test_two_masses_are_judged_by_dot_1_against_the_other():
    assert size_problem(np.array([10.0, 1.0]), CONFIG) == ("the largest blob is 10.0x the smallest "
                                                           "(> size_ratio_max 6): not dot 1 and the small dots")
    assert size_problem(np.array([3.0, 1.0]), CONFIG) is None
    assert size_problem(np.array([3.0]), CONFIG) is None


def test_the_small_dots_must_be_alike_from_the_largest_of_them_to_the_smallest():
    assert size_problem(np.array([10.0, 5.0, 4.0, 3.0]), CONFIG) == (
        "blobs 2..N differ in size 1.67x (>= size_ratio_min 1.5): they are not all small dots")
    assert size_problem(np.array([10.0, 4.0, 3.5, 3.0]), CONFIG) is None
    assert size_problem(np.array([0.5, 0.2, 0.2, 0.1]), CONFIG) is not None  # masses below 1 alike


def blob(mass: float, w: int, h: int) -> Blob:
    return Blob(5.0, 5.0, w * h, mass, 0.78, 1.0, 25.0, (0, 0, w, h), "border")


def test_a_border_blob_may_be_a_clipped_dot_unless_heavier_or_longer_than_the_whole_ones():
    whole = [blob(100.0, 10, 4), blob(80.0, 8, 8)]  # the widest whole blob: 10 px
    candidates = [blob(100.0, 15, 3), blob(100.0, 3, 15), blob(101.0, 5, 5), blob(50.0, 16, 2), blob(50.0, 30, 5)]
    assert could_be_clipped_dots(candidates, whole) == candidates[:2]
    assert could_be_clipped_dots(candidates, []) == candidates  # no whole blob to compare with


def dot(u: float, v: float, mass: float) -> Blob:
    return Blob(u, v, max(1, int(mass)), mass, 0.78, 1.0, 25.0, (int(u) - 3, int(v) - 3, 7, 7), "ok")


SQUARE = [(100.0, 50.0), (100.0, 90.0), (140.0, 90.0), (140.0, 50.0)]  # counter-clockwise on screen


def square_of(*masses: float) -> list[Blob]:
    return [dot(u, v, m) for (u, v), m in zip(SQUARE, masses, strict=True)]


def test_dot_1_must_be_size_ratio_min_times_the_second_largest_blob_not_the_third():
    order, problem = label_by_cue(square_of(10.0, 7.0, 5.0, 5.0), CONFIG)  # 10 / 7 = 1.43 < 1.5
    assert order is None and problem == ("blob sizes are ambiguous: largest / second-largest intensity-weighted "
                                         "area 1.43 < size_ratio_min 1.5, so dot 1 is unknown")
    order, problem = label_by_cue(square_of(3.0, 2.0, 2.0, 2.0), CONFIG)  # exactly 1.5: unambiguous
    assert problem is None and order.tolist() == [0, 1, 2, 3]
    order, problem = label_by_cue(square_of(0.9, 0.5, 0.5, 0.5), CONFIG)  # masses below 1: 1.8
    assert problem is None and order.tolist() == [0, 1, 2, 3]


def test_two_dots_are_told_apart_by_size_alone():
    two = WhiteBlobsConfig(count=2)
    order, problem = label_by_cue([dot(10.0, 10.0, 1.0), dot(30.0, 10.0, 1.2)], two)
    assert order is None and problem.startswith("blob sizes are ambiguous: largest / second-largest")
    order, problem = label_by_cue([dot(10.0, 10.0, 1.0), dot(30.0, 10.0, 2.0)], two)
    assert problem is None and order.tolist() == [1, 0]


def test_three_dots_too_close_in_angle_have_no_order():
    three = WhiteBlobsConfig(count=3)
    blobs = [dot(0.0, 0.0, 3.0), dot(100.0, 1.0, 1.0), dot(100.0, -1.0, 1.0)]  # 3.4 deg apart about their centroid
    order, problem = label_by_cue(blobs, three)
    assert order is None and problem.startswith("two blobs are only 3.4 deg apart around the blobs' centroid")


def test_blobs_exactly_min_angle_gap_apart_have_an_order():
    # on one line through their centroid the 2nd and 3rd are 0 deg apart: a gap of 0 passes min_angle_gap_deg 0
    blobs = [dot(-30.0, 0.0, 3.0), dot(10.0, 0.0, 1.0), dot(20.0, 0.0, 1.0)]
    order, problem = label_by_cue(blobs, WhiteBlobsConfig(count=3, min_angle_gap_deg=0.0))
    assert problem is None and order.tolist()[0] == 0


def test_the_smallest_angle_gap_is_over_every_pair_the_wrap_around_included():
    rng = np.random.default_rng(3)
    for _ in range(20):
        points = rng.uniform(-50.0, 50.0, (5, 2))
        offsets = points - points.mean(axis=0)
        angles = np.arctan2(offsets[:, 1], offsets[:, 0])
        pairs = [abs(a - b) for i, a in enumerate(angles) for b in angles[i + 1:]]
        brute_force = min(min(d, 2.0 * np.pi - d) for d in pairs)
        assert smallest_angle_gap_deg(points) == pytest.approx(np.degrees(brute_force))
    near_the_wrap = np.array([[-10.0, 1.0], [-10.0, -1.0], [10.0, 5.0], [10.0, -5.0]])  # +-174 deg: 11.4 apart
    assert smallest_angle_gap_deg(near_the_wrap) == pytest.approx(2.0 * np.degrees(np.arctan2(1.0, 10.0)))


def test_the_size_rules_at_their_exact_bounds_and_below_a_mass_of_1():
    assert size_problem(np.array([10.0, 3.0, 2.0]), CONFIG) == (
        "blobs 2..N differ in size 1.50x (>= size_ratio_min 1.5): they are not all small dots")
    assert size_problem(np.array([6.0, 1.0, 1.0]), CONFIG) is None  # exactly size_ratio_max
    assert size_problem(np.array([4.0, 0.5, 0.5]), CONFIG) == (
        "the largest blob is 8.0x the smallest (> size_ratio_max 6): not dot 1 and the small dots")


def test_as_many_candidates_as_can_be_searched_are_searched():
    dots = square_of(200.0, 100.0, 100.0, 100.0)
    far = [dot(400.0 + 30.0 * k, 400.0, 1000.0 * (k + 2)) for k in range(MAX_CANDIDATES - 4)]  # none fits
    picked, problem = pick_dots(dots + far, CONFIG)
    assert problem is None and picked == dots
    picked, problem = pick_dots(dots + far + [dot(10.0, 400.0, 5000.0)], CONFIG)
    assert picked is None and problem == (f"{MAX_CANDIDATES + 1} blobs pass the gates (> {MAX_CANDIDATES}): "
                                          f"too many to pick 4 dots from")


def test_more_blobs_than_dots_none_of_which_fit_are_said_so():
    blobs = [dot(10.0 * k, 5.0 * k * k, 100.0) for k in range(1, 6)]  # all alike: no dot 1
    picked, problem = pick_dots(blobs, CONFIG)
    assert picked is None and problem.endswith("; no 4 of them have the dots' sizes and order")
