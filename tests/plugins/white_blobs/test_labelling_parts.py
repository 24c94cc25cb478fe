"""white_blobs' labelling parts on blobs of the test's own, with known answers: why a frame cannot
be labelled (too many, too few or ambiguous blobs, at the border, rejected by shape), the greedy
matching of labels to blobs, the similarity between two views, the median of a few numbers, the
counter-clockwise order; when the cue's labels replace tracking's, where a tracked or hidden dot
is expected, a hidden dot's return refused for its size, tracking dropped for breaking the cue's
rules, a rival within the jump, a label lost earlier."""

from __future__ import annotations

import math

import numpy as np
import pytest

from uvs_plugins.white_blobs.centroid import Blob
from uvs_plugins.white_blobs.config import WhiteBlobsConfig
from uvs_plugins.white_blobs.cue import in_ccw_order
from uvs_plugins.white_blobs.labelling import Labeller, Labelling, associate, median, scene_summary, similarity_from
from uvs_plugins.white_blobs.measure import Detection


def blob(u: float, v: float, mass: float = 100.0, status: str = "ok", note: str = "") -> Blob:
    return Blob(u, v, int(mass / 10), mass, 0.78, 1.0, 25.0, (int(u) - 3, int(v) - 3, 7, 7), status, note)  # type: ignore[arg-type]


def summary(*blobs: Blob, count: int = 4) -> str:
    return scene_summary(Detection(list(blobs), 100, 25.0), count)


def test_too_many_blobs_are_counted_and_placed():
    assert summary(*(blob(10.0 * k, 5.0) for k in range(1, 6))) == (
        "5 blobs pass the gates, expected 4: at (10.0, 5.0), (20.0, 5.0), (30.0, 5.0), (40.0, 5.0), (50.0, 5.0); "
        "which are extra is unknown")


def test_too_few_blobs_are_counted_placed_and_the_others_said_why():
    assert summary(blob(10.0, 5.0), blob(20.0, 6.0), blob(0.5, 8.0, status="border"),
                   blob(30.0, 9.0, status="shape", note="aspect 3.00 > max_aspect 2")) == (
        "found 2 blobs, expected 4: at (10.0, 5.0), (20.0, 6.0); 1 blob(s) touch the image border at (0.5, 8.0); "
        "blob at (30.0, 9.0) rejected: aspect 3.00 > max_aspect 2")
    assert summary() == "found 0 blobs, expected 4"


def test_as_many_blobs_as_dots_that_the_cue_cannot_tell_apart_are_said_so():
    assert summary(*(blob(10.0 * k, 5.0) for k in range(1, 5))) == "found 4 blobs but cannot tell which are the dots"


def test_labels_go_to_the_nearest_blobs_closest_pairs_first_within_the_jump():
    previous = {0: (0.0, 0.0), 1: (10.0, 0.0), 2: (50.0, 50.0)}
    positions = [(9.0, 0.0), (1.0, 0.0), (4.0, 0.0)]
    assert associate(previous, positions, max_jump=5.0) == {0: 1, 1: 0}  # label 2 has nothing within 5 px
    assert associate({0: (0.0, 0.0)}, [(3.0, 4.0)], max_jump=5.0) == {0: 0}  # exactly 5 px away
    assert associate({0: (0.0, 0.0), 1: (2.0, 0.0)}, [(1.0, 0.0)], max_jump=5.0) == {0: 0}  # a tie: the earlier


def test_the_similarity_between_two_views_maps_one_onto_the_other():
    reference = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0]])
    turned = np.array([[10.0, 10.0], [10.0, 14.0], [6.0, 14.0], [6.0, 10.0]])  # x2, a quarter turn, moved
    a, ref_mean, cur_mean = similarity_from(reference, turned)
    assert a == pytest.approx(2j) and ref_mean == pytest.approx(1 + 1j) and cur_mean == pytest.approx(8 + 12j)
    assert similarity_from(reference[:1], turned[:1]) == (1.0, pytest.approx(0j), pytest.approx(10 + 10j))


@pytest.mark.parametrize("values, middle", [([3.0], 3.0), ([4.0, 1.0], 2.5), ([5.0, 1.0, 3.0], 3.0),
                                            ([7.0, 1.0, 5.0, 3.0], 4.0)])
def test_the_median_of_a_few_numbers(values, middle):
    assert median(values) == middle


def test_the_similarity_of_two_points_is_their_turn_and_scale_and_of_coincident_points_a_shift():
    a, _, _ = similarity_from(np.array([[0.0, 0.0], [1.0, 0.0]]), np.array([[0.0, 0.0], [0.0, 3.0]]))
    assert a == pytest.approx(3j)
    same = np.array([[4.0, 4.0], [4.0, 4.0]])
    assert similarity_from(same, same + 1.0)[0] == 1.0


SQUARE = [(100.0, 50.0), (140.0, 50.0), (140.0, 90.0), (100.0, 90.0)]


def labeller_with_whole_view(points=SQUARE, masses=(200.0, 100.0, 100.0, 100.0)) -> Labeller:
    labeller = Labeller(WhiteBlobsConfig())
    labeller._whole = {k: blob(u, v, mass) for k, ((u, v), mass) in enumerate(zip(points, masses, strict=True))}
    return labeller


def tracked(*blobs: Blob | None, inconsistent: bool = False) -> Labelling:
    return Labelling(list(blobs), np.array([b is not None for b in blobs]), inconsistent=inconsistent)


def test_the_cue_replaces_tracking_that_is_inconsistent_or_holds_no_label():
    labeller, dots = labeller_with_whole_view(), [blob(u, v) for u, v in SQUARE]
    assert labeller._cue_overrides(tracked(None, None, None, None), dots, {}, {})
    assert labeller._cue_overrides(tracked(None, None, None, None, inconsistent=True), dots, {}, {})


def test_the_cue_is_refused_where_a_hidden_dots_blob_has_not_its_size():
    labeller = labeller_with_whole_view()
    dots = [blob(u, v) for u, v in SQUARE]
    held = tracked(*dots[:3], None)
    hidden = {3: ((100.0, 90.0), 100.0 / 1.1)}  # the blob there has 1.1x the expected mass: within 15 %
    assert labeller._cue_overrides(held, dots, {3: (100.0, 90.0)}, hidden)
    assert not labeller._cue_overrides(held, dots, {3: (100.0, 90.0)}, {3: ((100.0, 90.0), 100.0 / 1.3)})
    small = [blob(u, v, 0.55) for u, v in SQUARE]  # masses below 1 are compared alike
    assert labeller._cue_overrides(tracked(*small[:3], None), small, {3: (100.0, 90.0)}, {3: ((100.0, 90.0), 0.5)})


def test_the_cue_agrees_with_tracking_when_it_keeps_each_carried_blob_and_puts_the_rest_where_expected():
    labeller = labeller_with_whole_view(points=[(0.0, 0.0), (500.0, 0.0), (500.0, 500.0), (0.0, 900.0)])
    dots = [blob(u, v) for u, v in SQUARE]  # not the whole view's shape: agreement alone decides
    held = tracked(*dots[:3], None)
    assert labeller._cue_overrides(held, dots, {3: (110.0, 95.0)}, {})  # 11.2 px from where it was expected
    assert labeller._cue_overrides(held, dots, {3: (100.0, 70.0)}, {})  # exactly the 20 px jump away
    assert not labeller._cue_overrides(held, dots, {3: (100.0, 69.0)}, {})  # 21 px
    assert labeller._cue_overrides(held, dots, {}, {})  # no guess for dot 4: nothing to disagree with
    other = tracked(blob(*SQUARE[0]), *dots[1:3], None)  # the cue's dot 1 is not the blob tracking carries
    assert not labeller._cue_overrides(other, dots, {3: (100.0, 90.0)}, {})


def test_the_cue_that_disagrees_is_taken_when_its_blobs_have_the_whole_views_shape():
    labeller = labeller_with_whole_view()
    moved = [blob(u + 30.0, v + 5.0) for u, v in SQUARE]
    held = tracked(blob(*SQUARE[0]), None, None, None)  # tracking lost its way: dot 1 elsewhere
    assert labeller._cue_overrides(held, moved, {}, {})


def test_blobs_have_the_whole_views_shape_within_a_tenth_of_the_targets_size():
    labeller = labeller_with_whole_view()
    # one corner of the 40 px square moved right by 3 px leaves the best similarity 0.052 of the
    # square's size (the RMS distance of its corners from their centroid) off; 5 px: 0.086; 10 px: 0.165
    for off, same in ((3.0, True), (5.0, True), (10.0, False)):
        points = [list(p) for p in SQUARE]
        points[2][0] += off
        assert labeller._has_the_whole_views_shape([blob(u, v) for u, v in points]) is same, off
    assert Labeller(WhiteBlobsConfig())._has_the_whole_views_shape([blob(u, v) for u, v in SQUARE])  # no view yet


def test_a_frame_that_cannot_be_labelled_gives_no_valid_label():
    lost = Labeller(WhiteBlobsConfig())._lost(Detection([], 100, 25.0), None)
    assert lost.valid.dtype == bool and not lost.valid.any() and lost.blobs == [None] * 4
    assert lost.reasons == ["found 0 blobs, expected 4"]


@pytest.mark.parametrize("scale", [1.0, 0.001], ids=["grey levels", "masses below 1"])
def test_a_blob_of_the_wrong_size_where_a_hidden_dot_should_be_is_not_taken_for_it(scale):
    masses = [200.0 * scale] + [100.0 * scale] * 3
    labeller = labeller_with_whole_view(masses=masses)
    labeller._last = {k: labeller._whole[k] for k in range(3)}  # dot 4 hidden since the whole view
    labeller._last_time = 0.0
    on_the_border = blob(100.0, 90.0, 50.0 * scale, status="border")  # where dot 4 should be, half its mass
    result = labeller.propose(Detection([*labeller._last.values(), on_the_border], 100, 25.0), 0.02)
    assert result.blobs[3] is None and not result.valid[3] and result.valid[:3].all()
    assert result.reasons[0] == ("dot 4 not back yet: the blob at (100.0, 90.0) where it should be has 0.50x its "
                                 "size (more than 15% off)")
    assert not [line for line in result.reasons if "touches the image border" in line]


def on_circle(*degrees: float, centre=(50.0, 40.0), radius=10.0) -> list[tuple[float, float]]:
    """Points at these counter-clockwise on-screen angles (v down) about `centre`."""
    return [(centre[0] + radius * math.cos(math.radians(a)), centre[1] - radius * math.sin(math.radians(a)))
            for a in degrees]


@pytest.mark.parametrize("degrees, ordered", [
    ((0, 90, 180, 270), True), ((90, 180, 270, 0), True), ((0, 270, 180, 90), False),
    ((0, 300, 100, 200), False),  # from the second point the rest would look in order
    ((0, 100, 300, 200), False)])  # the first two pairs in order, the last not
def test_points_are_in_counter_clockwise_order_from_the_first(degrees, ordered):
    assert in_ccw_order(on_circle(*degrees)) is ordered


def test_points_on_one_ray_from_the_centroid_are_not_in_order():
    assert not in_ccw_order([(-1.5, 1.0), (2.0, 0.0), (1.0, 0.0), (-1.5, -1.0)])  # the 2nd and 3rd at angle 0


def test_the_order_is_about_the_points_own_centroid():
    assert not in_ccw_order([(0.3, -1.6), (-0.4, -1.7), (-0.1, -0.3), (-0.3, 0.3)])  # near-degenerate, near 0


CCW = [(100.0, 50.0), (100.0, 90.0), (140.0, 90.0), (140.0, 50.0)]  # counter-clockwise on screen, v down


def test_where_a_tracked_label_is_expected_moves_on_at_its_velocity_and_only_with_time():
    labeller = Labeller(WhiteBlobsConfig())
    assert labeller.expected(1.0) == {}  # nothing tracked yet
    labeller._last = {0: blob(100.0, 50.0), 1: blob(140.0, 90.0)}
    labeller._velocity = {0: (100.0, -50.0)}  # label 1 has none: it stays where it was
    labeller._last_time = 2.0
    assert labeller.expected(2.5) == {0: (150.0, 25.0), 1: (140.0, 90.0)}
    assert labeller.expected(3.0) == {0: (200.0, 0.0), 1: (140.0, 90.0)}
    assert labeller.expected(1.0) == {0: (100.0, 50.0), 1: (140.0, 90.0)}  # time going back: no motion


def test_a_hidden_dot_is_expected_where_the_others_similarity_puts_it_with_its_mass_scaled():
    labeller = labeller_with_whole_view(points=CCW)
    doubled = {k: (120.0 + 2 * (u - 120.0), 70.0 + 2 * (v - 70.0)) for k, (u, v) in enumerate(CCW) if k != 2}
    ((position, mass),) = labeller._hidden(doubled).values()
    assert position == pytest.approx((160.0, 110.0)) and mass == pytest.approx(400.0)  # 100 x the scale squared
    assert labeller._hidden({}) == {}  # nothing to place it by


def test_tracking_out_of_the_cues_rules_drops_every_label():
    labeller = Labeller(WhiteBlobsConfig())
    masses = (200.0, 100.0, 100.0, 100.0)
    clockwise = Labelling([blob(u, v, m) for (u, v), m in zip(CCW[::-1], masses, strict=True)], np.ones(4, bool))
    labeller._check_against_cue_rules(clockwise)
    assert clockwise.inconsistent and not clockwise.valid.any() and clockwise.blobs == [None] * 4
    assert clockwise.reasons == ["tracking inconsistent: dots 1, 2, 3, 4 out of counter-clockwise order; labels "
                                 "dropped until all 4 dots are visible with an unambiguous size cue"]
    rival = Labelling([blob(u, v, m) for (u, v), m in zip(CCW, (200.0, 200.0, 100.0, 100.0), strict=True)],
                      np.ones(4, bool))
    labeller._check_against_cue_rules(rival)
    assert rival.reasons[0].startswith("tracking inconsistent: dot 2 no smaller than dot 1;")
    fine = Labelling([blob(u, v, m) for (u, v), m in zip(CCW, masses, strict=True)], np.ones(4, bool))
    labeller._check_against_cue_rules(fine)
    assert not fine.inconsistent and fine.valid.all()


def tracking_one(**last) -> Labeller:
    labeller = Labeller(WhiteBlobsConfig(count=1))
    labeller._last, labeller._last_time = {0: blob(100.0, 50.0)}, 0.0
    labeller._velocity = last.get("velocity", {})
    return labeller


def test_a_rival_blob_exactly_the_jump_away_makes_a_tracked_dot_ambiguous():
    result = tracking_one().propose(Detection([blob(101.0, 50.0), blob(100.0, 70.0)], 100, 25.0), 0.02)
    assert not result.valid[0] and result.valid.dtype == bool
    assert result.reasons[0] == ("dot 1 is ambiguous: blobs at (101.0, 50.0), (100.0, 70.0) are all within 20 px "
                                 "of where it was expected (100.0, 50.0)")


def test_a_dot_found_where_its_velocity_puts_it_is_not_looked_for_where_it_was():
    labeller = tracking_one(velocity={0: (500.0, 0.0)})  # expected 10 px on, at (110, 50)
    result = labeller.propose(Detection([blob(110.0, 50.0), blob(101.0, 50.0)], 100, 25.0), 0.02)
    assert result.reasons[0] == ("dot 1 is ambiguous: blobs at (110.0, 50.0), (101.0, 50.0) are all within 20 px "
                                 "of where it was expected (110.0, 50.0)")


def test_a_label_lost_earlier_waits_for_the_cue():
    labeller = Labeller(WhiteBlobsConfig())
    dots = [blob(u, v, 200.0 if k == 0 else 100.0) for k, (u, v) in enumerate(CCW[:3])]
    labeller._last, labeller._last_time = dict(enumerate(dots)), 0.0
    result = labeller.propose(Detection(dots, 100, 25.0), 0.02)
    assert result.valid.tolist() == [True, True, True, False]
    assert result.reasons[0] == ("dot 4 was lost in an earlier frame; it is relabelled only when all 4 dots are "
                                 "visible with an unambiguous size cue")


def test_three_tracked_dots_out_of_counter_clockwise_order_are_dropped():
    labeller = Labeller(WhiteBlobsConfig(count=3))
    clockwise = Labelling([blob(u, v, m) for (u, v), m in zip(CCW[2::-1], (200.0, 100.0, 100.0), strict=True)],
                          np.ones(3, bool))
    labeller._check_against_cue_rules(clockwise)
    assert clockwise.inconsistent and clockwise.valid.tolist() == [False] * 3


def whole_square(masses=(200.0, 100.0, 100.0, 100.0)) -> dict[int, Blob]:
    return {k: blob(u, v, m) for k, ((u, v), m) in enumerate(zip(CCW, masses, strict=True))}


@pytest.mark.parametrize("unit, change", [(1.0, 1.0), (1.0, 2.0), (1.0, 0.5), (0.001, 2.0)],
                         ids=["same", "nearer", "farther", "masses below 1"])
def test_the_whole_view_follows_dots_that_all_change_size_alike(unit, change):
    labeller = Labeller(WhiteBlobsConfig())
    labeller._whole = whole_square(tuple(unit * m for m in (200.0, 100.0, 100.0, 100.0)))
    now = {k: blob(b.u + 7.0, b.v, b.mass * change) for k, b in labeller._whole.items()}
    assert labeller._still_whole(now) is now


def test_the_whole_view_stays_while_one_dot_is_being_covered():
    labeller = Labeller(WhiteBlobsConfig())
    labeller._whole = whole_square()
    now = {k: blob(b.u + 7.0, b.v, b.mass * (0.9 if k == 2 else 1.0)) for k, b in labeller._whole.items()}
    assert labeller._still_whole(now) is labeller._whole


def accepted(labeller: Labeller, positions, timestamp: float, relabelled: bool = False) -> None:
    result = Labelling([blob(u, v) for u, v in positions], np.ones(len(positions), bool), relabelled=relabelled)
    labeller.accept(result, timestamp)


def test_the_velocity_is_the_motion_between_two_frames_over_their_time_apart():
    labeller = Labeller(WhiteBlobsConfig(count=1))
    accepted(labeller, [(100.0, 50.0)], 2.0)
    assert labeller._velocity == {}  # a first frame
    accepted(labeller, [(110.0, 70.0)], 2.5)
    assert labeller._velocity == {0: (20.0, 40.0)}
    accepted(labeller, [(110.0, 70.0)], 2.5)  # the same frame again: the velocity stays
    assert labeller._velocity == {0: (20.0, 40.0)}
    accepted(labeller, [(150.0, 90.0)], 3.5, relabelled=True)  # other dots under the old labels
    assert labeller._velocity == {}


def test_a_cue_problem_is_told_beside_what_tracking_could_not_place():
    labeller = Labeller(WhiteBlobsConfig())
    labeller._last, labeller._last_time = whole_square(), 0.0
    moved_away = blob(300.0, 300.0, 180.0)  # dot 4 gone; a blob near dot 1's size elsewhere: the cue is ambiguous
    result = labeller.propose(Detection([*list(labeller._last.values())[:3], moved_away], 100, 25.0), 0.02)
    assert result.valid.tolist() == [True, True, True, False]
    assert result.reasons[-1] == ("blob sizes are ambiguous: largest / second-largest intensity-weighted area "
                                  "1.11 < size_ratio_min 1.5, so dot 1 is unknown")


def test_the_cues_labels_are_valid_flags():
    result = Labeller(WhiteBlobsConfig()).propose(Detection(list(whole_square().values()), 100, 25.0), 0.0)
    assert result.valid.dtype == bool and result.valid.all() and not result.relabelled


def test_the_cue_replaces_tracking_that_holds_no_label_even_where_it_disagrees_and_has_another_shape():
    labeller = labeller_with_whole_view()
    skewed = [blob(u + 3.0 * k * k, v) for k, (u, v) in enumerate(SQUARE)]  # not the whole view's shape
    assert not labeller._has_the_whole_views_shape(skewed)
    assert labeller._cue_overrides(tracked(None, None, None, None), skewed, {0: (500.0, 500.0)}, {})


def test_the_shape_tolerance_is_a_tenth_of_the_dots_spread_about_their_own_centroid():
    far_right = [(u + 300.0, v - 20.0) for u, v in SQUARE]  # away from the image's diagonal
    labeller = labeller_with_whole_view(points=far_right)
    points = [list(p) for p in far_right]
    points[2][0] += 10.0  # 0.165 of the square's size off, as in the square's own place
    assert not labeller._has_the_whole_views_shape([blob(u, v) for u, v in points])


def test_dots_seen_in_one_point_have_the_shape_of_a_whole_view_in_one_point():
    labeller = labeller_with_whole_view(points=[(100.0, 50.0)] * 4)
    assert labeller._has_the_whole_views_shape([blob(120.0, 60.0) for _ in range(4)])  # residual 0 of size 0
