"""white_blobs' tracking windows in detail: a window around a point clipped to the image, the
seed pixel, overlapping windows merged (in chains too, touching ones not), a window's components
in raster order (also when something else is bright there), and when a component, grown by the
margin, is cut by a window edge that is not the image's; the windows' area gate, bounds
included, and what refuses a window (a dot's margin past its edge, not a speck's)."""

from __future__ import annotations

import numpy as np
import pytest

from uvs_plugins.white_blobs.components import ComponentLabels
from uvs_plugins.white_blobs.config import WhiteBlobsConfig
from uvs_plugins.white_blobs.windows import (
    cut_by_window,
    detect_in_windows,
    in_raster_order,
    label_regions,
    label_window,
    merge_overlapping,
    seed_pixel,
    window_around,
)


def test_a_window_is_the_square_around_the_point_clipped_to_the_image():
    assert window_around((30.4, 20.6), 5.5, 100, 80) == (24, 15, 36, 27)
    assert window_around((1.2, 1.7), 5.0, 100, 80) == (0, 0, 7, 7)
    assert window_around((98.0, 78.0), 5.0, 100, 80) == (93, 73, 100, 80)
    assert seed_pixel((30.99, 20.01)) == (30, 20)


def test_overlapping_windows_are_merged_into_their_bounding_box_in_chains_and_touching_ones_not():
    a, b, c, apart, touching = (0, 0, 10, 10), (8, 8, 20, 20), (18, 0, 30, 9), (50, 50, 60, 60), (60, 50, 70, 60)
    merged = merge_overlapping([(a, [(1, 1)]), (b, [(9, 9)]), (c, [(19, 1)]), (apart, [(55, 55)]),
                                (touching, [(65, 55)])])
    assert merged == [((0, 0, 30, 20), [(1, 1), (9, 9), (19, 1)]), (apart, [(55, 55)]), (touching, [(65, 55)])]


def two_dots(extra: bool = False) -> np.ndarray:
    grey = np.full((40, 40), 20, np.uint8)
    grey[25:29, 5:9] = 200  # the lower dot, seeded first
    grey[5:9, 20:24] = 200  # the upper one
    if extra:
        grey[15:17, 30:32] = 200
    return grey


def test_a_windows_components_are_numbered_in_raster_order_of_their_first_pixels():
    components, order = label_window(two_dots(), (0, 0, 40, 40), [(6, 26), (21, 6)], threshold=100)
    assert order == [1, 0]  # the upper dot first
    assert components.stats[order].tolist() == [[20, 5, 4, 4, 16], [5, 25, 4, 4, 16]]
    single = ComponentLabels.of_seeded_region((two_dots() > 100).astype(np.uint8) * 255, (0, 0), [(6, 26), (21, 6)])
    assert single is not None and in_raster_order(single, range(1, 2)) == [1]


def test_a_window_with_another_bright_blob_is_labelled_whole():
    components, order = label_window(two_dots(extra=True), (0, 0, 40, 40), [(6, 26), (21, 6)], threshold=100)
    assert order == [0, 1, 2]
    assert components.stats.tolist() == [[20, 5, 4, 4, 16], [30, 15, 2, 2, 4], [5, 25, 4, 4, 16]]


WINDOW = (10, 20, 50, 60)  # x0, y0, x1, y1 inside a 100 x 80 image


def cut(x: int, y: int, w: int, h: int, margin: int = 2, window=WINDOW) -> bool:
    return cut_by_window([x, y, w, h, w * h], window, margin, 100, 80)


def test_a_component_is_cut_once_its_margin_reaches_past_a_window_edge():
    assert not cut(12, 22, 5, 5) and not cut(12, 22, 36, 36)  # the margin ends on each edge
    assert cut(11, 22, 5, 5) and cut(12, 21, 5, 5) and cut(12, 22, 37, 5) and cut(12, 22, 5, 37)


def test_an_edge_of_the_window_on_the_images_edge_cuts_nothing():
    assert not cut(1, 22, 5, 5, window=(0, 20, 50, 60)) and not cut(12, 1, 5, 5, window=(10, 0, 50, 60))
    assert not cut(12, 22, 90, 5, window=(10, 20, 100, 60)) and not cut(12, 22, 5, 60, window=(10, 20, 50, 80))
    assert cut(1, 22, 5, 5, window=(1, 20, 50, 60)) and cut(12, 1, 5, 5, window=(10, 1, 50, 60))


def test_without_a_margin_a_component_touching_a_window_edge_is_cut():
    assert not cut(11, 21, 5, 5, margin=0) and not cut(12, 22, 37, 37, margin=0)
    assert cut(10, 22, 5, 5, margin=0) and cut(12, 22, 38, 5, margin=0) and cut(12, 22, 5, 38, margin=0)


def blobs_image() -> np.ndarray:
    grey = np.full((60, 60), 20, np.uint8)
    grey[20:22, 20:22] = 200  # area 4
    grey[30:33, 30:33] = 200  # area 9
    grey[20:22, 36:41] = 200  # area 10
    return grey


def test_the_windows_gate_components_by_area_with_both_bounds_included():
    config = WhiteBlobsConfig(min_area_px=4, max_area_px=9)
    regions = [((10, 10, 50, 50), [(20, 20), (30, 30), (36, 20)])]
    detection = detect_in_windows(blobs_image(), regions, 100, 20.0, config)
    assert detection is not None and detection.background == 20.0 and detection.threshold == 100
    assert sorted(blob.area_px for blob in detection.blobs) == [4, 9]


def test_a_speck_near_a_window_edge_is_no_reason_to_refuse_the_window():
    grey = np.full((60, 60), 20, np.uint8)
    grey[28:33, 28:33] = 200  # the dot
    grey[30, 12] = 200  # a speck 2 px inside the window's left edge, under min_area_px
    detection = detect_in_windows(grey, [((10, 10, 50, 50), [(30, 30)])], 100, 20.0, WhiteBlobsConfig())
    assert detection is not None and [blob.area_px for blob in detection.blobs] == [25]


def test_a_dot_whose_margin_leaves_the_window_refuses_it():
    grey = np.full((60, 60), 20, np.uint8)
    grey[44:48, 28:32] = 200  # 2 px above the window's bottom edge: its 3 px margin crosses it
    assert detect_in_windows(grey, [((10, 10, 50, 50), [(29, 45)])], 100, 20.0, WhiteBlobsConfig()) is None


@pytest.mark.parametrize("a, b, merged", [
    ((50, 0, 60, 10), (0, 0, 40, 10), None),  # apart in x, side by side in y
    ((0, 0, 40, 100), (50, 0, 60, 10), None),  # apart in x, the first taller than the second is wide
    ((50, 0, 60, 10), (0, 0, 40, 100), None),
    ((40, 0, 60, 10), (0, 0, 40, 10), None),  # touching in x
    ((0, 10, 10, 20), (0, 0, 10, 10), None),  # touching in y, either way round
    ((0, 0, 10, 10), (0, 10, 10, 20), None),
    ((10, 0, 30, 10), (20, 5, 40, 15), (10, 0, 40, 15)),  # overlapping: their bounding box
    ((20, 5, 40, 15), (10, 0, 30, 10), (10, 0, 40, 15))])
def test_two_windows_merge_exactly_when_they_overlap_in_both_axes(a, b, merged):
    expected = [(a, [(1, 1)]), (b, [(2, 2)])] if merged is None else [(merged, [(1, 1), (2, 2)])]
    assert merge_overlapping([(a, [(1, 1)]), (b, [(2, 2)])]) == expected


def two_windows_image(offset: tuple[int, int], second: tuple[int, int]) -> tuple[np.ndarray, list]:
    """A dark image with a dot in a 10x10 window at `offset` and one in a 10x10 window `second` px on."""
    grey = np.full((120, 120), 20, np.uint8)
    regions = []
    for dx, dy in ((0, 0), second):
        x0, y0 = offset[0] + dx, offset[1] + dy
        grey[y0 + 4:y0 + 7, x0 + 4:x0 + 7] = 200
        regions.append(((x0, y0, x0 + 10, y0 + 10), [(x0 + 5, y0 + 5)]))
    return grey, regions


@pytest.mark.parametrize("second, together", [((10, 30), True), ((2, 57), False)],
                         ids=["box 4x the windows", "box 4.02x"])
def test_windows_are_labelled_together_while_their_box_is_at_most_4_times_their_area(second, together):
    grey, regions = two_windows_image((5, 7), second)
    (first_window, first, members_1), (second_window, other, members_2) = label_regions(grey, regions, 100)
    assert (first is other) is together  # one labelling of the box, or one per window
    assert [first.stats[k].tolist() for k in members_1] == [[9, 11, 3, 3, 9]]
    assert [other.stats[k].tolist() for k in members_2] == [[9 + second[0], 11 + second[1], 3, 3, 9]]
    assert (first_window, second_window) == (regions[0][0], regions[1][0])
