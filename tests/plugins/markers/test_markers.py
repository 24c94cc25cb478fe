"""The markers extractor on synthetic marker images drawn exactly (uvs_plugins.markers.synthetic)."""

from __future__ import annotations

import numpy as np
import pytest

from uvs_core.config import load_pipeline
from uvs_core.errors import ConfigError
from uvs_core.faults.image_ops import add_gaussian_noise, fill_rectangle, gain_offset, gaussian_blur
from uvs_core.records import Frame
from uvs_plugins.markers import Markers
from uvs_plugins.markers import extractor as markers_extractor
from uvs_plugins.markers.detect import refine
from uvs_plugins.markers.synthetic import marker_frame, square_corners

SHAPE = (480, 640)


def frame(image: np.ndarray, seq: int = 1) -> Frame:
    return Frame(image=image, timestamp=0.02 * seq, seq=seq)


def tilted(centre, side, roll_deg, rng, jitter_px=4.0) -> np.ndarray:
    """A square's corners moved independently: a marker seen in perspective."""
    return square_corners(centre, side, roll_deg) + rng.normal(0.0, jitter_px, (4, 2))


def test_corners_are_ordered_by_id_then_corner_whatever_order_the_ids_are_listed_in():
    a, b = square_corners((200, 240), 100, 30), square_corners((450, 240), 90, -60)
    image = marker_frame(SHAPE, {3: a, 1: b})
    features = Markers.from_options(ids=[3, 1]).extract(frame(image))
    assert features.all_valid and features.lost_reason is None
    np.testing.assert_allclose(features.points, np.vstack([b, a]), atol=0.05)


def test_refined_corners_are_within_a_few_hundredths_of_a_pixel_of_the_truth():
    rng = np.random.default_rng(4)
    refined, polygon = Markers(), Markers.from_options(refine=False)
    errors, coarse = [], []
    for _ in range(20):
        centre = (rng.uniform(220, 420), rng.uniform(170, 310))
        truth = tilted(centre, rng.uniform(50, 150), rng.uniform(-180, 180), rng)
        image = marker_frame(SHAPE, {0: truth}, noise_std=1.0, rng=rng)
        refined.reset(), polygon.reset()
        errors += list(np.linalg.norm(refined.extract(frame(image)).points - truth, axis=1))
        coarse += list(np.linalg.norm(polygon.extract(frame(image)).points - truth, axis=1))
    assert np.mean(errors) < 0.04 and np.max(errors) < 0.15
    assert np.mean(coarse) > 5 * np.mean(errors)  # the refinement is what makes them sub-pixel


def test_a_marker_at_the_image_border_loses_its_corners_there_with_the_reason():
    truth = square_corners((60, 240), 110)  # corners 0 and 3 at u = 5 px
    features = Markers().extract(frame(marker_frame(SHAPE, {0: truth})))
    assert features.valid.tolist() == [False, True, True, False]
    assert np.isnan(features.points[[0, 3]]).all()
    np.testing.assert_allclose(features.points[[1, 2]], truth[[1, 2]], atol=0.05)
    assert "marker 0 corner 0" in features.lost_reason and "image border" in features.lost_reason


def test_a_marker_half_outside_the_image_is_not_found_and_said_so():
    features = Markers().extract(frame(marker_frame(SHAPE, {0: square_corners((10, 240), 110)})))
    assert not features.valid.any() and features.lost_reason == "marker 0 not found"


def test_a_marker_of_another_id_in_view_is_ignored():
    truth = square_corners((250, 240), 100, 10)
    extractor = Markers.from_options(ids=[0])
    features = extractor.extract(frame(marker_frame(SHAPE, {0: truth, 5: square_corners((480, 240), 100)})))
    assert features.all_valid and features.points.shape == (4, 2)
    np.testing.assert_allclose(features.points, truth, atol=0.05)
    assert extractor.diagnostics().ignored == [5]


def test_the_same_id_twice_in_view_is_ambiguous_and_reported():
    image = marker_frame(SHAPE, {0: square_corners((200, 240), 100)})
    image[:, 320:] = marker_frame((480, 320), {0: square_corners((160, 240), 100)})
    features = Markers().extract(frame(image))
    assert not features.valid.any() and "seen 2 times" in features.lost_reason


def test_a_partly_covered_marker_loses_its_corners_and_the_others_stay():
    a, b = square_corners((200, 240), 110), square_corners((450, 240), 110)
    image = marker_frame(SHAPE, {0: a, 1: b}).astype(float)
    fill_rectangle(image, np.array([450.0, 250.0]), (60.0, 50.0), 120.0)  # a hand over the middle of marker 1
    features = Markers.from_options(ids=[0, 1]).extract(frame(np.clip(image, 0, 255).astype(np.uint8)))
    assert features.valid.tolist() == [True] * 4 + [False] * 4
    assert features.lost_reason == "marker 1 not found"
    np.testing.assert_allclose(features.points[:4], a, atol=0.05)


def test_the_tracking_window_finds_the_corners_as_well_as_the_full_frame_and_falls_back_when_the_marker_leaves_it(
        monkeypatch):
    """Tracked, the refinement starts from the last frame's corners moved as the detector's moved
    and makes one pass; from the full frame's detection, two: both end within 0.05 px of the truth
    (grey noise of 1 level)."""
    made = []  # the passes of each refinement, in order

    def counted(grey, corners, half, passes=2):
        made.append(passes)
        return refine(grey, corners, half, passes)
    monkeypatch.setattr(markers_extractor, "refine", counted)
    rng = np.random.default_rng(2)
    windowed, full = Markers(), Markers.from_options(track_in_windows=False)
    centre = np.array([250.0, 200.0])
    for seq in range(1, 8):
        centre += (12.0, 6.0)
        truth = square_corners(centre, 100, 5 * seq)
        image = marker_frame(SHAPE, {0: truth}, noise_std=1.0, rng=rng)
        a, b = windowed.extract(frame(image, seq)), full.extract(frame(image, seq))
        for found in (a, b):
            assert found.all_valid and np.linalg.norm(found.points - truth, axis=1).max() < 0.05
        assert windowed.diagnostics().search == ("full" if seq == 1 else "windows")
        assert made[-2:] == ([2, 2] if seq == 1 else [1, 2])  # windowed, then full
    jumped = marker_frame(SHAPE, {0: square_corners((150, 380), 100)})  # 250 px away: outside the window
    assert windowed.extract(frame(jumped, 9)).all_valid and windowed.diagnostics().search == "full"


@pytest.mark.parametrize("fault", ["noise", "blur", "brightness"])
def test_the_fault_cameras_image_faults_leave_the_corners_sub_pixel(fault):
    """The fault camera's painters (uvs_core.faults.image_ops) on a marker frame."""
    truth = square_corners((320, 240), 110, 20)
    image = marker_frame(SHAPE, {0: truth}).astype(float)
    rng = np.random.default_rng(0)
    image = {"noise": lambda x: add_gaussian_noise(x, 3.0, rng), "blur": lambda x: gaussian_blur(x, 1.5),
             "brightness": lambda x: gain_offset(x, 0.6, 20.0)}[fault](image)
    features = Markers().extract(frame(np.clip(np.rint(image), 0, 255).astype(np.uint8)))
    assert features.all_valid
    assert np.linalg.norm(features.points - truth, axis=1).max() < 0.2


def pipeline_with(tmp_path, features_block: str):
    text = (f"arm: {{type: sapien_arm}}\ncamera: {{type: sapien_camera}}\nfeatures:\n{features_block}"
            "estimator: {type: kalman}\ncontroller: {type: proportional}\n"
            "task: {desired: {features: [1, 2, 3, 4, 5, 6, 7, 8]}, start: {joints: [0, 0, 0, 0, 0, 0]}}\n")
    path = tmp_path / "p.yaml"
    path.write_text(text)
    return path


@pytest.mark.parametrize("block, expected, line", [
    ("  type: markers\n  dictionary: apriltag_99h1\n", "(got 'apriltag_99h1')", 5),
    ("  type: markers\n  ids: [0, 4, 0]\n", "ids [0] are listed more than once", 5),
    ("  type: markers\n  ids: []\n", "at least 1 item", 5),
    ("  type: markers\n  dictionary: aruco_4x4_50\n  ids: [50]\n", "ids [50] are not in aruco_4x4_50", 6),
])
def test_bad_options_are_refused_at_validate_time_with_the_line(uvs_host, tmp_path, block, expected, line):
    with pytest.raises(ConfigError) as caught:
        load_pipeline(pipeline_with(tmp_path, block), uvs_host)
    message = str(caught.value)
    assert expected in message and f"p.yaml:{line}:" in message, message


@pytest.mark.parametrize("image, says", [(np.zeros((0, 640), np.uint8), "image is empty"),
                                         (np.full((48, 64), 2.0), "values must lie in [0, 1]"),
                                         (np.zeros((48, 64, 4), np.uint8), "grey (H, W) or BGR")])
def test_a_bad_image_is_refused_naming_the_markers_extractor(image, says):
    with pytest.raises(ValueError, match=r"^markers: ") as raised:
        Markers().extract(frame(image))
    assert says in str(raised.value)
