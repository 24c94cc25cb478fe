"""The camera faults' image operations with known answers: a rectangle's edge pixels get their
exact coverage, a disc's its 4 x 4 samples' (those on the edge count inside), each centred where
asked, clipped to the image and nothing painted off it; the seeded noise drawn in float32; the
blur mirroring the edge pixel; the bright dots found, those touching an edge left out."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from uvs_core.faults import image_ops


def blank(height: int = 6, width: int = 12) -> np.ndarray:
    return np.zeros((height, width), np.float32)


def test_a_rectangle_covers_its_edge_pixels_by_the_part_inside_it():
    image = blank()
    image_ops.fill_rectangle(image, np.array([5.25, 5.0]), (2.5, 2.4), 100.0)  # u 4.0..6.5, v 3.8..6.2 (clipped at 6)
    expected = blank()
    expected[3:6, 4:7] = 100.0 * np.outer([0.2, 1.0, 1.0], [1.0, 1.0, 0.5])
    np.testing.assert_allclose(image, expected, atol=1e-4)


def test_a_rectangle_with_partial_pixels_on_every_side_paints_its_area():
    image = blank(10, 12)
    image_ops.fill_rectangle(image, np.array([5.5, 4.5]), (3.5, 2.5), 80.0)  # u 3.75..7.25, v 3.25..5.75
    expected = blank(10, 12)
    expected[3:6, 3:8] = 80.0 * np.outer([0.75, 1.0, 0.75], [0.25, 1.0, 1.0, 1.0, 0.25])
    np.testing.assert_allclose(image, expected, atol=1e-4)
    assert image.sum() == pytest.approx(80.0 * 3.5 * 2.5)


def test_a_rectangle_blends_into_the_image_and_paints_every_channel():
    image = np.full((6, 12, 3), 40.0, np.float32)
    image_ops.fill_rectangle(image, np.array([5.75, 2.0]), (3.5, 2.0), 200.0)  # u 4.0..7.5, rows 1 and 2
    expected = np.full((6, 12, 3), 40.0, np.float32)
    expected[1:3, 4:8] = (40.0 + 160.0 * np.array([1.0, 1.0, 1.0, 0.5]))[None, :, None]
    np.testing.assert_allclose(image, expected)


@pytest.mark.parametrize("fill", ["disc", "rectangle"])
def test_a_shape_off_the_image_paints_nothing_and_one_pixel_wide_is_painted(fill):
    def paint(image, centre, size):
        if fill == "disc":
            image_ops.fill_disc(image, np.array(centre), size / 2, 255.0)
        else:
            image_ops.fill_rectangle(image, np.array(centre), (size, size), 255.0)
    for centre in ([-10.0, 3.0], [5.0, -10.0], [30.0, 3.0], [5.0, 30.0]):
        image = blank()
        paint(image, centre, 4.0)
        assert (image == 0).all(), centre
    image = blank()
    paint(image, [5.5, 2.5], 0.6)  # within pixel (row 2, col 5)
    assert image[2, 5] > 0 and np.count_nonzero(image) == 1


def test_a_disc_counts_the_samples_on_its_edge_inside():
    image = blank()
    # centred a quarter-sample off a corner: the 4 x 4 samples of the pixels around it lie on a 0.25 px grid
    # through the centre, 13 of them within 0.5 px: the centre, 8 neighbours, and 4 exactly on the edge
    image_ops.fill_disc(image, np.array([5.125, 3.125]), 0.5, 160.0)
    assert image.sum() == pytest.approx(160.0 * 13 / 16)


def test_a_disc_is_centred_where_asked_with_its_area():
    image = blank(16, 20)
    image_ops.fill_disc(image, np.array([10.3, 7.6]), 3.3, 1.0)
    rows, cols = np.indices(image.shape)
    total = image.sum()
    centroid = np.array([(image * (cols + 0.5)).sum(), (image * (rows + 0.5)).sum()]) / total
    np.testing.assert_allclose(centroid, [10.3, 7.6], atol=0.02)
    assert total == pytest.approx(math.pi * 3.3**2, rel=0.01)


def test_pixel_noise_is_the_seeded_normal_draw_added_in_float32():
    image = np.full((4, 5), 100.0, np.float32)
    noisy = image_ops.add_gaussian_noise(image, 3.0, np.random.default_rng(7))
    assert noisy.dtype == np.float32
    np.testing.assert_array_equal(noisy, image + 3.0 * np.random.default_rng(7).standard_normal((4, 5), np.float32))


def test_the_blur_mirrors_the_image_at_its_edge_pixel():
    image = blank(8, 8)
    image[:, 0] = 255.0  # a bright edge column
    blurred = image_ops.gaussian_blur(image, 1.5)
    np.testing.assert_array_equal(blurred, cv2.GaussianBlur(image, (0, 0), 1.5, borderType=cv2.BORDER_REFLECT))
    assert not np.array_equal(blurred, cv2.GaussianBlur(image, (0, 0), 1.5))  # OpenCV's default mirrors around it


def dots_image(channels: int | None = None) -> np.ndarray:
    image = np.full((40, 60), 20, np.uint8)
    cv2.circle(image, (30, 20), 4, 230, -1)  # the one inside
    for x, y in ((0, 20), (59, 20), (30, 0), (30, 39)):  # one touching each edge
        cv2.circle(image, (x, y), 3, 230, -1)
    image[5, 5] = image[5, 6] = 230  # a speck of 2 px
    return image if channels is None else cv2.cvtColor(image, cv2.COLOR_GRAY2BGR)


@pytest.mark.parametrize("channels", [None, 3], ids=["grey", "bgr"])
def test_the_bright_dots_are_those_inside_the_image_and_not_specks(channels):
    (dot,) = image_ops.find_bright_dots(dots_image(channels))
    np.testing.assert_allclose(dot.centre, [30.5, 20.5])  # pixel (20, 30)'s centre
    assert dot.radius == pytest.approx(4.0 + image_ops.HALF_PIXEL_DIAGONAL + image_ops.EDGE_MARGIN_PX)


def test_a_shape_over_the_images_corner_paints_the_part_inside():
    image = blank()
    image_ops.fill_rectangle(image, np.array([0.5, 0.5]), (3.0, 3.0), 90.0)  # u, v from -1 to 2
    expected = blank()
    expected[0:2, 0:2] = 90.0
    np.testing.assert_allclose(image, expected)


def test_working_images_are_float32_and_go_back_rounded_and_clipped():
    assert image_ops.to_float(np.array([[1, 2]], np.uint8)).dtype == np.float32
    assert image_ops.to_uint8(np.array([255.6, 254.4, -0.6, 0.4, 127.5])).tolist() == [255, 254, 0, 0, 128]


def test_a_speck_of_three_pixels_is_a_dot_and_a_bright_frame_round_the_image_is_not():
    image = np.full((40, 60), 20, np.uint8)
    image[:2, :] = image[-2:, :] = image[:, :2] = image[:, -2:] = 230  # a lit edge all round
    image[20, 30:33] = 230  # 3 px
    (dot,) = image_ops.find_bright_dots(image)
    np.testing.assert_allclose(dot.centre, [31.5, 20.5])
