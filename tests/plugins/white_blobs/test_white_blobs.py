"""Tests of the white_blobs feature extractor on synthetic images with known sub-pixel centres."""

from __future__ import annotations

import time

import numpy as np
import pytest
from pydantic import ValidationError

from uvs_core.testing.synthetic_images import SMALL_RADIUS, dot_radii, frame_of, render_discs, square_target
from uvs_plugins import white_blobs
from uvs_plugins.white_blobs import WhiteBlobs

SHAPE = (480, 640)


def scene(centres, radii=None, **render):
    radii = dot_radii(len(centres)) if radii is None else radii
    return render_discs(SHAPE, centres, radii, **render)


def extract(image, extractor=None, seq=0):
    return (extractor or WhiteBlobs()).extract(frame_of(image, seq))


def random_targets(rng, n):
    for _ in range(n):
        centre = (320 + rng.uniform(-120, 120), 240 + rng.uniform(-90, 90))
        yield square_target(centre, half_side=rng.uniform(35, 80), roll_deg=rng.uniform(0, 360))


def centroid_errors(supersample, noise_std=0.0, n=25, seed=1):
    rng = np.random.default_rng(seed)
    errors = []
    for centres in random_targets(rng, n):
        features = extract(scene(centres, supersample=supersample, noise_std=noise_std, rng=rng))
        assert features.all_valid, features.lost_reason
        errors.append(np.linalg.norm(features.points - centres, axis=1))
    return np.concatenate(errors)


# --- accuracy ---------------------------------------------------------------------------------

@pytest.mark.parametrize("supersample, mean_bound, max_bound", [(16, 0.02, 0.03), (8, 0.02, 0.03)])
def test_anti_aliased_centroids_are_sub_pixel_accurate(supersample, mean_bound, max_bound):
    errors = centroid_errors(supersample)
    assert errors.mean() <= mean_bound and errors.max() <= max_bound, (errors.mean(), errors.max())


def test_centroids_stay_accurate_with_sensor_noise():
    errors = centroid_errors(16, noise_std=2.0)
    assert errors.mean() <= 0.02 and errors.max() <= 0.05, (errors.mean(), errors.max())


def test_aliased_discs_have_a_bounded_error():
    # One sample per pixel: edge pixels are all-or-nothing, so the error is a fraction of a pixel.
    errors = centroid_errors(1)
    assert errors.mean() <= 0.15 and errors.max() <= 0.4, (errors.mean(), errors.max())


@pytest.mark.parametrize("offset", [0.5, 0.0])
def test_pixel_centres_are_at_index_plus_half(offset):
    # A disc centred on a pixel centre (or corner) renders symmetrically: its centroid is exact.
    centres = square_target((320 + offset, 240 + offset), half_side=60)
    centres = np.round(centres - offset) + offset
    features = extract(scene(centres))
    np.testing.assert_allclose(features.points, centres, atol=1e-6)


def test_grey_bgr_and_float_images_agree():
    grey = scene(square_target(roll_deg=20), noise_std=1.0)
    reference = extract(grey).f
    bgr = np.dstack([grey] * 3)
    np.testing.assert_allclose(extract(bgr).f, reference, atol=1e-9)
    np.testing.assert_allclose(extract(grey.astype(np.float32) / 255.0).f, reference, atol=1e-9)
    np.testing.assert_allclose(extract(grey[:, :, None]).f, reference, atol=1e-9)


# --- labelling --------------------------------------------------------------------------------

def shoelace_v_down(points):
    u, v = points[:, 0], points[:, 1]
    return 0.5 * float(np.sum(u * np.roll(v, -1) - np.roll(u, -1) * v))


def test_label_order_is_largest_first_then_counter_clockwise_on_screen():
    centres = square_target()
    features = extract(scene(centres))
    assert features.all_valid and features.lost_reason is None
    np.testing.assert_allclose(features.points, centres, atol=0.02)
    # Counter-clockwise as seen on screen (v down) is a negative shoelace area in (u, v) coordinates.
    assert shoelace_v_down(features.points) < 0


@pytest.mark.parametrize("roll_deg", [0, 37, 89, 90, -90, 135, 180, 270])
@pytest.mark.parametrize("centre", [(320, 240), (250.3, 300.7)])
def test_labels_are_invariant_under_roll_and_translation(roll_deg, centre):
    centres = square_target(centre, roll_deg=roll_deg)
    features = extract(scene(centres))
    assert features.all_valid, features.lost_reason
    np.testing.assert_allclose(features.points, centres, atol=0.03)


def test_equal_dots_are_not_labelled():
    centres = square_target(roll_deg=90)
    features = extract(scene(centres, radii=[SMALL_RADIUS] * 4))
    assert not features.valid.any()
    assert "ambiguous" in features.lost_reason and "size_ratio_min" in features.lost_reason
    assert np.isnan(features.f).all()


def test_dots_in_line_with_their_centroid_are_not_labelled():
    centres = np.array([[200.0, 200.0], [300.0, 200.0], [200.0, 300.0], [210.0, 210.0]])
    features = extract(scene(centres))
    assert not features.valid.any() and "deg apart" in features.lost_reason


# --- tracking ---------------------------------------------------------------------------------

def test_tracking_keeps_labels_through_a_slow_roll_and_drift():
    extractor = WhiteBlobs()
    for step in range(41):  # 3 deg and ~1.4 px per frame, 120 deg in all
        centres = square_target((280 + step, 220 + step), half_side=70, roll_deg=3.0 * step)
        features = extract(scene(centres), extractor, seq=step)
        assert features.all_valid, (step, features.lost_reason)
        np.testing.assert_allclose(features.points, centres, atol=0.03)
        assert features.seq == step + 1 and features.frame_seq == step
        assert not extractor.diagnostics().relabelled
    assert extractor.diagnostics().tracking


def track(extractor, centres_sequence, radii=None):
    for seq, centres in enumerate(centres_sequence):
        assert extract(scene(centres, radii), extractor, seq).all_valid


def test_tracking_carries_labels_where_the_size_cue_alone_is_ambiguous():
    extractor = WhiteBlobs()
    track(extractor, [square_target(roll_deg=a) for a in (0, 2, 4)])
    centres = square_target(roll_deg=6)
    faint_cue = [5.6, 5, 5, 5]  # area ratio 1.25 < size_ratio_min 1.5, but dot 1 still largest
    assert "ambiguous" in extract(scene(centres, faint_cue)).lost_reason
    features = extract(scene(centres, faint_cue), extractor)
    assert features.all_valid
    np.testing.assert_allclose(features.points, centres, atol=0.03)


def test_tracking_that_contradicts_the_size_cue_is_replaced_by_the_cue():
    extractor = WhiteBlobs()
    centres = square_target()
    track(extractor, [centres])
    swapped = [SMALL_RADIUS, SMALL_RADIUS, 7.5, SMALL_RADIUS]  # dot 3 is now the large one
    features = extract(scene(centres, swapped), extractor)
    assert features.all_valid and extractor.diagnostics().relabelled
    np.testing.assert_allclose(features.points, centres[[2, 3, 0, 1]], atol=0.03)


def test_tracking_that_contradicts_the_size_cue_without_a_full_view_is_lost():
    extractor = WhiteBlobs()
    centres = square_target()
    track(extractor, [centres])
    features = extract(scene(centres[:3], [SMALL_RADIUS, SMALL_RADIUS, 7.5]), extractor)  # dot 4 gone
    assert not features.valid.any()
    assert features.lost_reason.startswith("tracking inconsistent: dot 2, dot 3 no smaller than dot 1")
    assert not extractor.diagnostics().tracking


def test_a_jump_beyond_the_bound_is_relabelled_from_the_cue_or_reported():
    extractor = WhiteBlobs()
    track(extractor, [square_target()])
    jumped = square_target((380, 240))  # 60 px > track_max_jump_px
    features = extract(scene(jumped), extractor)
    assert features.all_valid
    np.testing.assert_allclose(features.points, jumped, atol=0.03)
    features = extract(scene(square_target((320, 240)), [5.6, 5, 5, 5]), extractor)
    assert not features.valid.any()
    assert "not found within 20 px" in features.lost_reason


def test_tracking_follows_a_fast_steady_motion_from_where_the_velocity_puts_each_dot():
    extractor = WhiteBlobs()
    faint_cue = [5.6, 5, 5, 5]  # only tracking can label these frames
    track(extractor, [square_target((200 + 30 * k, 240)) for k in range(2)])  # the cue labels: 30 px/frame
    for k in range(2, 8):  # 30 px per frame > track_max_jump_px 20, and slowly turning
        centres = square_target((200 + 30 * k, 240 + k), roll_deg=2.0 * k)
        features = extract(scene(centres, faint_cue), extractor, seq=k)
        assert features.all_valid, (k, features.lost_reason)
        np.testing.assert_allclose(features.points, centres, atol=0.03)
    # a sudden stop is 30 px from the velocity's guess, but where the dots were: still tracked
    stopped = square_target((410, 247), roll_deg=14.0)
    features = extract(scene(stopped, faint_cue), extractor, seq=8)
    assert features.all_valid, features.lost_reason
    np.testing.assert_allclose(features.points, stopped, atol=0.03)
    # 30 px from where they were and from where the velocity (now zero) puts them: reported, not mislabelled
    jumped = extract(scene(square_target((440, 247), roll_deg=14.0), faint_cue), extractor, seq=9)
    assert not jumped.valid.any() and "not found within 20 px of where it was expected" in jumped.lost_reason


def test_dots_whose_motion_turns_back_stay_tracked_beside_a_border_blob_the_cue_would_refuse():
    """A dither (or any reversal) of 12 px a frame puts a dot 24 px off its constant-velocity guess
    but 12 px from where it was. The cue cannot stand in here: a dot-sized blob cut by the border
    could be a clipped dot, so without tracking the four would be lost."""
    extractor = WhiteBlobs()
    border_blob = [[3.0, 300.0]]  # appears once the dots are tracked (at the first frame it is refused)
    u_offsets = [0, 12, 24, 36, 24, 12, 0, 12, 24]  # turns back at frames 4 and 7
    for seq, du in enumerate(u_offsets):
        centres = square_target((300 + du, 240), half_side=60, roll_deg=10)
        image = with_blobs(centres, border_blob, [5.0]) if seq >= 2 else scene(centres)
        features = extractor.extract(frame_at(image, seq, seq * 0.02))
        assert features.all_valid, (seq, features.lost_reason)
        np.testing.assert_allclose(features.points, centres, atol=0.03)
        assert not extractor.diagnostics().relabelled


def test_reset_forgets_the_tracked_labels():
    extractor = WhiteBlobs()
    track(extractor, [square_target()])
    extractor.reset()
    features = extract(scene(square_target(), [5.6, 5, 5, 5]), extractor)
    assert not features.valid.any() and "ambiguous" in features.lost_reason


# --- bad scenes -------------------------------------------------------------------------------

def test_a_missing_dot_is_reported_with_the_count():
    features = extract(scene(square_target()[:3]))
    assert not features.valid.any()
    assert features.lost_reason.startswith("found 3 blobs, expected 4")


def test_two_dots_lost_while_tracking_are_each_named_in_one_reason():
    extractor = WhiteBlobs()
    centres = square_target()
    track(extractor, [centres])
    features = extract(scene(centres[[0, 3]], dot_radii(2)), extractor)
    assert features.valid.tolist() == [True, False, False, True]
    first, second = features.lost_reason.split("; ")
    assert first.startswith("dot 2 not found within") and second.startswith("dot 3 not found within")


def test_a_dot_lost_while_tracking_is_named_and_regained_through_the_cue():
    extractor = WhiteBlobs()
    centres = square_target()
    track(extractor, [centres])
    features = extract(scene(centres[[0, 1, 3]], dot_radii(3)), extractor)
    assert features.valid.tolist() == [True, True, False, True]
    assert features.lost_reason.startswith("dot 3 not found within")
    np.testing.assert_allclose(features.points[[0, 1, 3]], centres[[0, 1, 3]], atol=0.03)
    # Dot 3 comes back; the cue (all four visible) relabels it.
    features = extract(scene(centres), extractor)
    assert features.all_valid


def test_an_extra_blob_is_reported_not_guessed():
    centres = np.vstack([square_target(), [[500.0, 100.0]]])
    radii = [7.5, 5, 5, 5, 5]
    features = extract(scene(centres, radii))
    assert not features.valid.any()
    assert features.lost_reason.startswith("5 blobs pass the gates, expected 4")
    assert "(500.0, 100.0)" in features.lost_reason


def test_while_tracking_an_extra_blob_only_blocks_the_dots_it_could_be_confused_with():
    extractor = WhiteBlobs()
    centres = square_target()
    track(extractor, [centres])
    far = extract(scene(np.vstack([centres, [[500.0, 100.0]]]), [7.5, 5, 5, 5, 5]), extractor)
    assert far.all_valid
    near_dot2 = centres[1] + [14.0, 0.0]
    close = extract(scene(np.vstack([centres, [near_dot2]]), [7.5, 5, 5, 5, 5]), extractor)
    assert close.valid.tolist() == [True, False, True, True]
    assert "dot 2 is ambiguous" in close.lost_reason


def test_a_blob_touching_the_border_is_lost():
    centres = square_target((320, 240), half_side=60) + [0.0, 0.0]
    centres[3] = [636.0, 120.0]  # dot 4 runs off the right edge
    features = extract(scene(centres))
    assert not features.valid.any() and "border" in features.lost_reason


def test_a_large_bright_object_at_the_border_does_not_hide_four_whole_dots():
    """A robot link or a lamp cut by the image edge: larger than every dot, so it cannot be a
    clipped dot, and the four whole dots are labelled. A border blob as small as a dot could be
    one, and the frame stays ambiguous."""
    centres = square_target((320, 240), half_side=60)
    link = extract(scene(np.vstack([centres, [[0.0, 30.0]]]), [7.5, 5, 5, 5, 60.0]))
    assert link.all_valid
    np.testing.assert_allclose(link.points, centres, atol=0.03)
    clipped_dot = extract(scene(np.vstack([centres, [[2.0, 30.0]]]), [7.5, 5, 5, 5, 5.0]))
    assert not clipped_dot.valid.any() and "touch the image border" in clipped_dot.lost_reason


def test_a_dim_sliver_at_the_border_does_not_hide_four_whole_dots():
    """A robot link just entering the view: fainter than the dots (less mass than the large one)
    but far longer than any dot is wide, so it cannot be a clipped dot."""
    centres = square_target((320, 240), half_side=60)
    image = scene(centres)
    image[120:180, 0:3] = 170  # 3 x 60 px at the left edge: above the threshold, half a dot's mass
    features = extract(image)
    assert features.all_valid
    np.testing.assert_allclose(features.points, centres, atol=0.03)


def test_a_tracked_dot_reaching_the_border_is_lost_and_the_others_kept():
    extractor = WhiteBlobs()
    track(extractor, [square_target((560 + 6 * k, 240), half_side=60) for k in range(2)])
    edge = square_target((577, 240), half_side=60)  # dots 3 and 4 (radius 5) at u = 637: clipped
    features = extract(scene(edge), extractor)
    assert features.valid.tolist() == [True, True, False, False]
    assert "dot 3 touches the image border" in features.lost_reason
    assert "dot 4 touches the image border" in features.lost_reason
    np.testing.assert_allclose(features.points[:2], edge[:2], atol=0.03)
    # The clipped dots stay tracked, so they are valid again as soon as they are fully inside.
    inside = square_target((568, 240), half_side=60)
    features = extract(scene(inside), extractor)
    assert features.all_valid
    np.testing.assert_allclose(features.points, inside, atol=0.03)


def test_shape_gates_reject_a_streak():
    image = scene(square_target())
    image[400:404, 100:160] = 255  # a 60 x 4 px bright streak
    features = extract(image)
    assert features.all_valid
    extractor = WhiteBlobs()
    extract(image, extractor)
    rejected = [b.blob for b in extractor.diagnostics().blobs if b.blob.status == "shape"]
    assert len(rejected) == 1 and "fill ratio" not in rejected[0].note and "aspect" in rejected[0].note


def test_a_frame_without_dots_yields_no_blobs_even_with_noise():
    image = render_discs(SHAPE, [], [], noise_std=5.0)
    features = extract(image)
    assert features.lost_reason == "found 0 blobs, expected 4"


# --- interface --------------------------------------------------------------------------------

@pytest.mark.parametrize("image, message", [
    ([[0, 1], [2, 3]], "numpy array"),
    (np.zeros((0, 640), np.uint8), "empty"),
    (np.zeros((480,), np.uint8), "shape"),
    (np.zeros((48, 64, 4), np.uint8), "shape"),
    (np.zeros((48, 64), np.uint16), "dtype"),
    (np.zeros((48, 64), np.int32), "dtype"),
    (np.full((48, 64), np.nan, np.float32), "non-finite"),
    (np.full((48, 64), 2.0), "[0, 1]"),
])
def test_invalid_images_raise_value_error(image, message):
    with pytest.raises(ValueError, match="white_blobs") as raised:
        extract(image)
    assert message in str(raised.value)


def test_config_rejects_unknown_keys_and_bad_values():
    with pytest.raises(ValidationError, match="Extra inputs"):
        WhiteBlobs.Config(treshold=100)
    with pytest.raises(ValidationError):
        WhiteBlobs.Config(threshold="auto")
    with pytest.raises(ValidationError):
        WhiteBlobs.Config(threshold=255)
    with pytest.raises(ValidationError, match="exceeds max_area_px"):
        WhiteBlobs.Config(min_area_px=100, max_area_px=10)
    assert WhiteBlobs.from_options(threshold=128, count=4).config.threshold == 128


def test_fixed_threshold_works_too():
    centres = square_target(roll_deg=10)
    features = WhiteBlobs.from_options(threshold=128).extract(frame_of(scene(centres)))
    np.testing.assert_allclose(features.points, centres, atol=0.03)


def test_the_stage_passes_the_uvs_conformance_checks():
    from uvs_core.testing import check_stage_class
    check_stage_class(WhiteBlobs)


def test_the_entry_point_registers_the_stage():
    from importlib import metadata

    from uvs_core.host import ENTRY_POINT_GROUP, PluginHost
    (entry_point,) = [ep for ep in metadata.entry_points(group=ENTRY_POINT_GROUP) if ep.name == "white_blobs"]
    assert entry_point.load() is white_blobs
    host = PluginHost(discover="none")
    host.register(entry_point.load(), name="white_blobs")
    assert host.registry.get("features", "white_blobs") is WhiteBlobs
    assert WhiteBlobs().n_points == 4


@pytest.mark.wall_clock  # times the extraction
def test_a_640x480_frame_takes_a_few_milliseconds():
    image = scene(square_target(), noise_std=2.0)
    extractor = WhiteBlobs()
    extract(image, extractor)
    start = time.perf_counter()
    for seq in range(50):
        extract(image, extractor, seq)
    per_frame = (time.perf_counter() - start) / 50
    assert per_frame < 0.010, f"{per_frame * 1e3:.2f} ms per frame"  # ~1-2 ms measured; loose for CI


# --- distractors ------------------------------------------------------------------------------

def with_blobs(centres, extra_centres, extra_radii, **render):
    """The four dots plus other bright discs."""
    return scene(np.vstack([centres, extra_centres]), np.concatenate([dot_radii(4), extra_radii]), **render)


@pytest.mark.parametrize("what, extra_centres, extra_radii", [
    ("a lamp far larger than the dots", [[520.0, 380.0]], [25.0]),
    ("a speck far smaller than the small dots", [[480.0, 90.0]], [2.2]),
    ("a lamp and a speck", [[520.0, 380.0], [120.0, 400.0]], [25.0, 2.2]),
])
def test_the_dots_are_picked_out_from_blobs_of_other_sizes(what, extra_centres, extra_radii):
    centres = square_target(roll_deg=25)
    features = extract(with_blobs(centres, extra_centres, extra_radii))
    assert features.all_valid, (what, features.lost_reason)
    np.testing.assert_allclose(features.points, centres, atol=0.03)


@pytest.mark.parametrize("draw", ["streak", "ring", "corner"])
def test_blobs_of_the_wrong_shape_are_ignored(draw):
    centres = square_target(roll_deg=10)
    image = scene(centres)
    if draw == "streak":  # elongated: aspect > max_aspect
        image[400:405, 80:150] = 255
    elif draw == "ring":  # hollow: fill ratio < min_fill_ratio
        image[380:420, 480:520] = 255
        image[385:415, 485:515] = 25
    else:  # an L of two bars: low fill
        image[60:100, 500:506] = 255
        image[94:100, 500:540] = 255
    extractor = WhiteBlobs()
    features = extract(image, extractor)
    assert features.all_valid, features.lost_reason
    np.testing.assert_allclose(features.points, centres, atol=0.03)
    assert [b.blob.status for b in extractor.diagnostics().blobs].count("shape") == 1


def test_a_second_dot_like_blob_is_ambiguous_and_reported():
    centres = square_target()
    for extra_radius in (5.0, 7.5):  # a fifth small dot, or a second large one
        features = extract(with_blobs(centres, [[520.0, 380.0]], [extra_radius]))
        assert not features.valid.any()
        assert features.lost_reason.startswith("5 blobs pass the gates, expected 4")
        assert "which are extra is unknown" in features.lost_reason


def test_a_lamp_does_not_stand_in_for_a_hidden_dot_at_acquisition():
    """Three dots and a lamp are four blobs, but not four dots (the lamp is not dot 1, dot 1 is
    not a small dot): reported, not labelled."""
    centres = square_target()
    image = scene(np.vstack([centres[[0, 1, 3]], [[520.0, 380.0]]]), [7.5, 5, 5, 25.0])
    features = extract(image)
    assert not features.valid.any() and "size" in features.lost_reason


@pytest.mark.parametrize("windows", [True, False])
def test_a_dot_like_distractor_away_from_the_dots_never_takes_a_label_while_tracking(windows):
    extractor = WhiteBlobs(WhiteBlobs.Config(track_in_windows=windows))
    centres = square_target()
    track(extractor, [centres])
    far = [[520.0, 380.0]]
    features = extract(with_blobs(centres, far, [5.0]), extractor, seq=1)
    assert features.all_valid
    np.testing.assert_allclose(features.points, centres, atol=0.03)
    # Dot 3 hidden: the distractor completes four blobs that fit the cue, and must not become a dot.
    features = extract(scene(np.vstack([centres[[0, 1, 3]], far]), [7.5, 5, 5, 5]), extractor, seq=2)
    assert features.valid.tolist() == [True, True, False, True]
    assert "dot 3 not found" in features.lost_reason
    np.testing.assert_allclose(features.points[[0, 1, 3]], centres[[0, 1, 3]], atol=0.03)
    features = extract(with_blobs(centres, far, [5.0]), extractor, seq=3)  # dot 3 back, distractor still there
    assert features.all_valid
    np.testing.assert_allclose(features.points, centres, atol=0.03)


# --- occlusion and re-acquisition -------------------------------------------------------------

def occluded(image, centre, radius=11.0, grey=0):
    """The image with a dark disc (a hand, a tool) of `radius` px painted over `centre`."""
    rows, cols = np.ogrid[:image.shape[0], :image.shape[1]]
    image = image.copy()
    image[(cols + 0.5 - centre[0]) ** 2 + (rows + 0.5 - centre[1]) ** 2 <= radius ** 2] = grey
    return image


def frame_at(image, seq, timestamp):
    from uvs_core.records import Frame
    return Frame(image=image, timestamp=timestamp, seq=seq)


@pytest.mark.parametrize("hidden", [0, 1, 2, 3])
@pytest.mark.parametrize("period_s", [0.02, 0.3])  # 10 frames hidden: 0.2 s, or 3 s
def test_a_hidden_dot_returns_under_its_own_label_after_the_others_moved(hidden, period_s):
    extractor = WhiteBlobs()
    # The other dots drift 0.6 px and roll 0.3 deg a frame: 6 px and 3 deg while the dot is hidden.
    def target(k):
        return square_target((300 + 0.6 * k, 240 - 0.3 * k), half_side=60, roll_deg=0.3 * k)
    distractor = [[540.0, 400.0]]  # dot-sized, so the cue alone cannot tell which four are the dots
    seq = 0
    for k in range(3):
        features = extractor.extract(frame_at(scene(target(k)), seq, seq * period_s))
        assert features.all_valid
        seq += 1
    for k in range(3, 13):
        centres = target(k)
        image = occluded(with_blobs(centres, distractor, [5.0]), centres[hidden])
        features = extractor.extract(frame_at(image, seq, seq * period_s))
        visible = [j for j in range(4) if j != hidden]
        assert features.valid.tolist() == [j != hidden for j in range(4)], (k, features.lost_reason)
        assert f"dot {hidden + 1} " in features.lost_reason
        assert np.isnan(features.points[hidden]).all()
        np.testing.assert_allclose(features.points[visible], centres[visible], atol=0.03)
        seq += 1
    centres = target(13)
    features = extractor.extract(frame_at(with_blobs(centres, distractor, [5.0]), seq, seq * period_s))
    assert features.all_valid, features.lost_reason
    np.testing.assert_allclose(features.points, centres, atol=0.03)  # the same physical dot, the same label


@pytest.mark.parametrize("hidden", [0, 2])
def test_a_dot_covered_gradually_by_a_sliding_occluder_is_taken_back_when_whole(hidden):
    """An occluder that slides onto a tracked dot over several frames: the dot is still tracked
    while partly covered, but its reference size is the whole dot's, so it is taken back (under
    its own label) when the occluder has slid off, and not refused as too large."""
    extractor = WhiteBlobs()
    centres = square_target((320, 240), half_side=60, roll_deg=10)
    seq = 0
    for _ in range(3):
        assert extractor.extract(frame_at(scene(centres), seq, seq * 0.02)).all_valid
        seq += 1
    radius, partly_covered = 14.0, 0
    for dx in [30, 28, 26, 24, 22, 20, 18, 16, 14, 12, 10, 8, 6, 4, 2, 0, 0, 0]:  # from the right, 2 px a frame
        image = occluded(scene(centres), centres[hidden] + [dx, 0.0], radius=radius)
        features = extractor.extract(frame_at(image, seq, seq * 0.02))
        partly_covered += int(features.valid[hidden] and dx < 20)  # still tracked, smaller
        seq += 1
    assert partly_covered > 0 and not features.valid[hidden]
    features = extractor.extract(frame_at(scene(centres), seq, seq * 0.02))  # the occluder is lifted away
    assert features.all_valid, features.lost_reason
    np.testing.assert_allclose(features.points, centres, atol=0.03)


def test_a_dot_partly_covered_while_the_target_moves_is_looked_for_where_the_others_put_it():
    """An occluder covers part of dot 3 for 20 frames, moving with it, while the target moves on
    1.5 px a frame; then it covers the dot, then it is lifted. The reference view kept for the
    dot's return is one moment's view of all four dots, so the others place the hidden dot where
    it is now, not where it was when the occluder first touched it (30 px off by then)."""
    extractor = WhiteBlobs()

    def target(k):
        return square_target((250 + 1.5 * k, 240), half_side=60, roll_deg=10)

    distractor = [[540.0, 400.0]]  # dot-sized, so the cue alone cannot tell which four are the dots
    for seq in range(3):
        assert extractor.extract(frame_at(scene(target(seq)), seq, seq * 0.02)).all_valid
    partly_covered = 0
    for seq, dx in enumerate([14.0] * 20 + [0.0] * 3, start=3):
        centres = target(seq)
        image = occluded(with_blobs(centres, distractor, [5.0]), centres[2] + [dx, 0.0], radius=14.0)
        partly_covered += int(extractor.extract(frame_at(image, seq, seq * 0.02)).valid[2] and dx > 0)
    assert partly_covered == 20  # tracked all along, smaller
    seq = 26
    centres = target(seq)
    features = extractor.extract(frame_at(with_blobs(centres, distractor, [5.0]), seq, seq * 0.02))
    assert features.all_valid, features.lost_reason
    np.testing.assert_allclose(features.points, centres, atol=0.03)


def test_a_partly_uncovered_dot_is_not_taken_back_until_whole():
    extractor = WhiteBlobs()
    centres = square_target()
    track(extractor, [centres])
    assert not extract(occluded(scene(centres), centres[2]), extractor, seq=1).valid[2]
    half = occluded(scene(centres), centres[2] + [12.0, 0.0])  # the dark disc slides off to the right
    features = extract(half, extractor, seq=2)
    assert not features.valid[2] and "dot 3 not back yet" in features.lost_reason
    features = extract(scene(centres), extractor, seq=3)
    assert features.all_valid
    np.testing.assert_allclose(features.points, centres, atol=0.03)


def test_a_different_blob_where_a_hidden_dot_was_is_not_taken_for_it():
    extractor = WhiteBlobs()
    centres = square_target()
    track(extractor, [centres])
    extract(scene(centres[[0, 1, 3]], [7.5, 5, 5]), extractor, seq=1)
    features = extract(scene(centres, [7.5, 5, 9, 5]), extractor, seq=2)  # a larger blob where dot 3 was
    assert not features.valid[2] and "dot 3 not back yet" in features.lost_reason


# --- tracking windows -------------------------------------------------------------------------

def moving_frames(n, noise_std=2.0):
    rng = np.random.default_rng(3)
    for k in range(n):
        centres = square_target((250 + 1.7 * k, 220 + 0.9 * k), half_side=60 + 0.3 * k, roll_deg=1.1 * k)
        yield centres, scene(centres, noise_std=noise_std, rng=rng)


def test_windowed_tracking_gives_the_full_frame_centroids():
    windowed = WhiteBlobs()
    frames = list(moving_frames(30))
    first = extract(frames[0][1], windowed, seq=0)
    held = windowed.diagnostics().threshold
    # The full-frame path at the threshold the windows hold: the very same numbers.
    full_at_held = WhiteBlobs(WhiteBlobs.Config(threshold=held, track_in_windows=False))
    full_otsu = WhiteBlobs(WhiteBlobs.Config(track_in_windows=False))
    extract(frames[0][1], full_at_held), extract(frames[0][1], full_otsu)
    assert first.all_valid
    for seq, (centres, image) in enumerate(frames[1:], start=1):
        features = extract(image, windowed, seq)
        assert windowed.diagnostics().search == "windows", seq
        assert features.all_valid
        np.testing.assert_allclose(features.f, extract(image, full_at_held, seq).f, rtol=0, atol=1e-9)
        np.testing.assert_allclose(features.f, extract(image, full_otsu, seq).f, rtol=0, atol=2e-3)
        np.testing.assert_allclose(features.points, centres, atol=0.05)


def test_dots_jumping_out_of_their_windows_fall_back_to_the_full_frame():
    extractor = WhiteBlobs()
    track(extractor, [square_target((300, 240)), square_target((300, 240))])
    assert extractor.diagnostics().search == "windows"
    jumped = square_target((345, 250))  # the whole target, far out of the windows
    features = extract(scene(jumped), extractor, seq=2)
    assert extractor.diagnostics().search == "full"
    assert features.all_valid, features.lost_reason  # the cue labels all four again
    np.testing.assert_allclose(features.points, jumped, atol=0.03)
    assert extract(scene(jumped), extractor, seq=3).all_valid  # (at rest again: no velocity)
    # One dot alone far from where the others put it: not the rigid target's dot, so not taken.
    alone = jumped.copy()
    alone[2] += [45.0, 10.0]
    features = extract(scene(alone), extractor, seq=4)
    assert extractor.diagnostics().search == "full"
    assert features.valid.tolist() == [True, True, False, True] and "dot 3 not found" in features.lost_reason


def test_a_blob_cut_by_a_window_edge_falls_back_to_the_full_frame():
    extractor = WhiteBlobs()
    centres = square_target((300, 240))
    track(extractor, [centres, centres])
    # A lamp whose edge enters dot 2's window: the window cannot tell how large it is.
    features = extract(with_blobs(centres, [centres[1] + [40.0, 0.0]], [16.0]), extractor, seq=2)
    assert extractor.diagnostics().search == "full"
    assert features.all_valid
    np.testing.assert_allclose(features.points, centres, atol=0.03)


def test_windows_search_only_while_every_dot_is_tracked():
    extractor = WhiteBlobs()
    centres = square_target()
    track(extractor, [centres, centres])
    extract(scene(centres[[0, 1, 3]], [7.5, 5, 5]), extractor, seq=2)
    assert extractor.diagnostics().search == "full"
    extract(scene(centres[[0, 1, 3]], [7.5, 5, 5]), extractor, seq=3)
    assert extractor.diagnostics().search == "full"  # to find the hidden dot wherever it reappears
    extract(scene(centres), extractor, seq=4)
    extract(scene(centres), extractor, seq=5)
    assert extractor.diagnostics().search == "windows"


def test_tracking_led_astray_by_a_fast_motion_gives_way_to_the_cue():
    """The target moves by one dot spacing in a frame: tracking matches dots 3 and 4 to the blobs
    of dots 2 and 1 and loses 1 and 2. The cue's four blobs have the target's shape, so its labels
    win (a distractor standing in for a dot would not have it)."""
    extractor = WhiteBlobs()
    track(extractor, [square_target((300, 240), half_side=30)] * 2)
    moved = square_target((360, 240), half_side=30)
    features = extract(scene(moved), extractor, seq=2)
    assert features.all_valid, features.lost_reason
    np.testing.assert_allclose(features.points, moved, atol=0.03)
    assert extractor.diagnostics().relabelled



@pytest.mark.parametrize("seed", range(6))
def test_windows_give_the_full_frame_numbers_on_random_scenes(seed):
    """Random moving targets with sensor noise, specks by the dots, a dot-sized distractor passing
    dot 3 and dot 2 covered for a while: wherever the windows serve a frame, every blob they find
    has the centroid, mass, background, shape and status of a full-frame search at the same
    threshold, and the features are those blobs; elsewhere the extractor searches the full frame."""
    rng = np.random.default_rng(seed)
    centre, velocity = np.array([rng.uniform(200, 440), rng.uniform(160, 320)]), rng.uniform(-2.5, 2.5, 2)
    half_side, roll, roll_rate = rng.uniform(35, 70), rng.uniform(0, 360), rng.uniform(-1.5, 1.5)
    noise, supersample = float(rng.choice([0.0, 2.0, 4.0])), int(rng.choice([1, 2, 4]))
    windowed, served, fell_back = WhiteBlobs(), 0, 0
    for k in range(24):
        centres = square_target(centre + k * velocity, half_side=half_side + 0.2 * k, roll_deg=roll + roll_rate * k)
        extra = [centres[k % 4] + rng.uniform(-22, 22, 2)] if k % 3 == 0 else []
        radii = [rng.uniform(0.8, 1.8)] if extra else []
        if k >= 10:
            extra.append(centres[2] + [50.0 - 3.0 * (k - 10), 4.0])
            radii.append(SMALL_RADIUS)
        image = with_blobs(centres, np.reshape(extra, (-1, 2)), radii, supersample=supersample,
                           noise_std=noise, rng=rng)
        if 16 <= k < 19:
            image = occluded(image, centres[1], radius=9.0, grey=25)
        features = extract(image, windowed, seq=k)
        report = windowed.diagnostics()
        if report.search != "windows":
            fell_back += k > 0
            continue
        served += 1
        assert features.all_valid
        full = WhiteBlobs(WhiteBlobs.Config(threshold=report.threshold, track_in_windows=False))
        extract(image, full, seq=k)
        in_full = {b.blob.bbox: b.blob for b in full.diagnostics().blobs}
        for blob in (b.blob for b in report.blobs):
            twin = in_full[blob.bbox]
            assert (blob.status, blob.area_px) == (twin.status, twin.area_px)
            np.testing.assert_allclose([blob.u, blob.v, blob.mass, blob.background, blob.aspect],
                                       [twin.u, twin.v, twin.mass, twin.background, twin.aspect], rtol=1e-12, atol=1e-9)
        labelled = {(b.blob.u, b.blob.v) for b in report.blobs if b.label is not None}
        assert {tuple(point) for point in features.points.tolist()} == labelled
    assert served >= 8 and fell_back >= 1
