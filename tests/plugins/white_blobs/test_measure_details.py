"""white_blobs' image checks, measurement and diagnostics in detail: a float image's bad values
counted in the message, its range [0, 1] taken whole and rounded to grey levels; no diagnostics
before the first frame, then every blob of the frame with its 1-based label and the image's
median; Otsu's threshold as OpenCV's, the median grey level, the threshold's floor, the area and
border gates at their bounds, a blob's support and measuring window, a BGR image's luminance, a
clipped dot's missing numbers."""

from __future__ import annotations

import warnings

import cv2
import numpy as np
import pytest

from uvs_core.records import Frame
from uvs_core.testing.synthetic_images import BACKGROUND, dot_radii, frame_of, render_discs, square_target
from uvs_plugins.white_blobs import WhiteBlobs
from uvs_plugins.white_blobs.centroid import Blob, classify, measure_blobs, measuring_window
from uvs_plugins.white_blobs.components import ComponentLabels
from uvs_plugins.white_blobs.config import WhiteBlobsConfig
from uvs_plugins.white_blobs.measure import (
    area_gated,
    as_grey_uint8,
    choose_threshold,
    grey_histogram,
    histogram_median,
    otsu_threshold,
)


def test_a_float_image_with_non_finite_values_is_refused_with_their_count():
    image = np.full((8, 8), 0.5)
    image[1, 1], image[2, 2], image[3, 3] = np.nan, np.inf, -np.inf
    with pytest.raises(ValueError) as raised:
        as_grey_uint8(image, who="my_stage")
    assert str(raised.value) == "my_stage: float image contains 3 non-finite values (NaN or inf)"


def test_a_float_image_spanning_exactly_0_to_1_is_rounded_to_grey_levels():
    image = np.array([[0.0, 0.5, 1.0], [0.25, 0.002, 0.998]], np.float32)
    assert as_grey_uint8(image).tolist() == [[0, 128, 255], [64, 1, 254]]


def test_diagnostics_are_none_before_the_first_frame_then_each_blob_with_its_label():
    extractor = WhiteBlobs()
    assert extractor.diagnostics() is None
    centres = square_target((320.0, 240.0), half_side=60.0, roll_deg=10.0)
    image = render_discs((480, 640), centres, dot_radii(4))
    extractor.extract(frame_of(image, 0))
    report = extractor.diagnostics()
    assert report is not None and report.search == "full"
    assert sorted(blob.label for blob in report.blobs) == [1, 2, 3, 4]
    for blob in report.blobs:  # each labelled blob sits on the dot of its label
        np.testing.assert_allclose([blob.blob.u, blob.blob.v], centres[blob.label - 1], atol=0.1)
    assert report.background == pytest.approx(BACKGROUND, abs=1)


def test_otsus_threshold_from_the_histogram_is_opencvs():
    rng = np.random.default_rng(5)
    for _ in range(5):
        grey = np.clip(np.concatenate([rng.normal(40, 8, 3000), rng.normal(170, 20, 800)]), 0, 255).astype(np.uint8)
        grey = grey.reshape(38, 100)
        expected, _ = cv2.threshold(grey, 0, 255, cv2.THRESH_BINARY + cv2.THRESH_OTSU)
        assert otsu_threshold(grey_histogram(grey)) == int(expected)


def test_the_median_grey_level_and_the_threshold_floor_below_white():
    grey = np.array([[10, 10, 10, 200, 250]], np.uint8)
    assert histogram_median(grey_histogram(grey)) == 10.0
    assert histogram_median(grey_histogram(np.array([[1, 2, 3, 4, 5, 6, 7]], np.uint8))) == 4.0
    config = WhiteBlobsConfig()  # otsu, with min_contrast above the background
    assert choose_threshold(grey_histogram(np.full((4, 4), 250, np.uint8)), config, 250.0) == 254  # 255 still passes


def test_the_area_gate_keeps_both_bounds():
    labels = ComponentLabels(np.zeros((1, 1), np.int32), np.array([[0, 0, 1, 1, a] for a in (3, 4, 9, 10)], np.int32))
    assert area_gated(labels, WhiteBlobsConfig(min_area_px=4, max_area_px=9)) == [1, 2]


def test_a_bgr_image_is_turned_grey_by_its_luminance_not_one_channel():
    bgr = np.zeros((4, 4, 3), np.uint8)
    bgr[..., 0], bgr[..., 1], bgr[..., 2] = 10, 100, 200
    np.testing.assert_array_equal(as_grey_uint8(bgr), cv2.cvtColor(bgr, cv2.COLOR_BGR2GRAY))
    assert as_grey_uint8(bgr)[0, 0] != 10


def test_an_image_that_is_not_an_array_is_named_by_its_type():
    with pytest.raises(ValueError) as raised:
        as_grey_uint8([[0, 1]])
    assert str(raised.value) == "white_blobs: image must be a numpy array, got list"


def test_a_blob_is_classified_at_the_exact_bounds_of_its_gates():
    config = WhiteBlobsConfig()  # border_margin_px 2, and the fill-ratio and aspect gates
    m, size = config.border_margin_px, 30

    def status(x, y, w, h, fill=0.8, aspect=1.0):
        return classify(x, y, w, h, size, size, fill, aspect, config)

    assert status(m, m, size - 2 * m, size - 2 * m) == ("ok", "")  # exactly m px in from every edge
    over = size - 2 * m + 1  # one pixel into the margin on the far side
    for x, y, w, h in ((m - 1, m, 10, 10), (m, m - 1, 10, 10), (m, m, over, 10), (m, m, 10, over)):
        assert status(x, y, w, h) == ("border", "within 2 px of the image border"), (x, y, w, h)
    assert status(5, 5, 10, 10, config.min_fill_ratio, config.max_aspect) == ("ok", "")  # the gates' own values pass


def test_a_blob_measures_its_support_the_component_grown_by_one_less_than_the_margin():
    grey = np.full((30, 30), 20, np.uint8)
    grey[13:16, 13:16] = 200  # the component
    grey[14, 18] = 60  # 3 columns right of it: outside the support (the component grown by margin 3 - 1 = 2)
    grey[14, 17] = 70  # 2 columns right: inside
    components = ComponentLabels.of((grey > 100).astype(np.uint8) * 255)
    (dot,) = measure_blobs(grey, [(components, 0)], WhiteBlobsConfig(), 20.0)
    assert dot.mass == pytest.approx(9 * 180 + 50) and dot.area_px == 9 and dot.fill_ratio == 1.0
    assert measuring_window((1, 2, 3, 3), 3, 100, 80) == (0, 0, 7, 8)


def test_a_dot_tracked_onto_the_border_gives_no_numbers_and_the_frame_its_timestamp():
    from uvs_plugins.white_blobs.extractor import feature_vector
    from uvs_plugins.white_blobs.labelling import Labelling
    border = Blob(1.0, 2.0, 9, 900.0, 0.8, 1.0, 20.0, (0, 0, 3, 3), "border")
    f = feature_vector(Labelling([border, None], np.array([False, False])))
    assert np.isnan(f).all() and f.shape == (4,)
    centres = square_target((320.0, 240.0), half_side=60.0)
    features = WhiteBlobs().extract(Frame(render_discs((480, 640), centres, dot_radii(4)), 12.5, 3))
    assert features.timestamp == 12.5 and features.frame_seq == 3


def test_otsus_threshold_warns_of_nothing_at_the_histograms_empty_ends():
    histogram = np.zeros(256, np.float32)
    histogram[[30, 200]] = (90.0, 10.0)  # no pixel below 30 nor above 200: divisions by 0 there
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert otsu_threshold(histogram) == 30
