"""Connected components as white_blobs labels them, on masks of the test's own: the runs of a row,
the boxes separated by empty rows and columns, components labelled box by box (the same as over
the whole frame), by one flood fill per seed (or refused when a seed misses its dot or something
else is foreground), or over a region; and each component's first pixel in raster order, also
in a region placed away from the image's corner."""

from __future__ import annotations

import cv2
import numpy as np

from uvs_plugins.white_blobs.components import ComponentLabels, foreground_boxes, true_runs


def mask_of(*shapes: tuple[int, int, int, int], size: tuple[int, int] = (20, 30)) -> np.ndarray:
    """A uint8 mask (255 foreground) with filled rectangles (x0, y0, x1, y1), ends excluded."""
    mask = np.zeros(size, np.uint8)
    for x0, y0, x1, y1 in shapes:
        mask[y0:y1, x0:x1] = 255
    return mask


def diamond(mask: np.ndarray, x: int, y: int) -> None:
    """A diamond of 13 pixels centred at (x, y): its first row holds only (x, y - 2)."""
    for dy, half in ((-2, 0), (-1, 1), (0, 2), (1, 1), (2, 0)):
        mask[y + dy, x - half:x + half + 1] = 255


def test_the_runs_of_a_row_are_its_start_stop_pairs():
    flags = np.array([True, True, False, False, True, False, True])
    assert true_runs(flags).tolist() == [[0, 2], [4, 5], [6, 7]]
    assert true_runs(np.zeros(3, bool)).shape == (0, 2)


def test_the_boxes_are_cut_by_empty_rows_then_empty_columns():
    mask = mask_of((2, 1, 5, 3), (10, 2, 12, 4), (4, 8, 7, 9))
    assert foreground_boxes(mask) == [(2, 1, 5, 4), (10, 1, 12, 4), (4, 8, 7, 9)]


def test_components_labelled_box_by_box_are_those_of_the_whole_frame():
    mask = mask_of((2, 1, 5, 3), (10, 2, 12, 4), (4, 8, 7, 9))
    diamond(mask, 20, 12)
    components = ComponentLabels.of(mask)
    n, labels, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8, ltype=cv2.CV_32S)
    assert len(components.stats) == n - 1 == 4
    assert sorted(map(tuple, components.stats.tolist())) == sorted(map(tuple, stats[1:, :5].tolist()))
    for k, (x, y, w, h, area) in enumerate(components.stats.tolist()):
        assert (components.labels[y:y + h, x:x + w] == k + 1).sum() == area


def test_a_components_first_pixel_is_its_first_in_raster_order_in_a_region_away_from_the_corner():
    mask = np.zeros((12, 14), np.uint8)
    diamond(mask, 6, 5)
    mask[9:11, 2:4] = 255
    region = ComponentLabels.of_region(mask.copy(), origin=(40, 30))
    assert region.stats.tolist() == [[44, 33, 5, 5, 13], [42, 39, 2, 2, 4]]
    assert region.first_pixel(0) == (33, 46) and region.first_pixel(1) == (39, 42)
    whole = ComponentLabels.of(mask)
    assert whole.first_pixel(0) == (3, 6)


def test_seeded_components_are_measured_by_their_flood_fill():
    mask = np.zeros((12, 14), np.uint8)
    diamond(mask, 6, 5)
    mask[9:11, 2:4] = 255
    seeded = ComponentLabels.of_seeded_region(mask.copy(), (40, 30), [(46, 35), (42, 39)])
    assert seeded is not None
    assert seeded.stats.tolist() == [[44, 33, 5, 5, 13], [42, 39, 2, 2, 4]]
    assert seeded.first_pixel(0) == (33, 46) and seeded.origin == (40, 30)


def test_seeds_that_miss_their_dot_share_one_or_leave_others_unlabelled_are_refused():
    mask = np.zeros((12, 14), np.uint8)
    diamond(mask, 6, 5)
    mask[9:11, 2:4] = 255
    for seeds in ([(46, 35), (40, 30)],  # the second on background
                  [(46, 35), (45, 35)],  # both in the diamond
                  [(46, 35)],  # the square left over
                  [(46, 35), (60, 35)]):  # outside the region
        assert ComponentLabels.of_seeded_region(mask.copy(), (40, 30), seeds) is None, seeds


def test_seeds_on_the_regions_first_row_and_column_count_and_one_past_its_last_does_not():
    mask = np.zeros((6, 8), np.uint8)
    mask[0, 0:2] = mask[4:6, 7] = 255
    seeded = ComponentLabels.of_seeded_region(mask.copy(), (10, 20), [(10, 20), (17, 25)])
    assert seeded is not None and seeded.stats.tolist() == [[10, 20, 2, 1, 2], [17, 24, 1, 2, 2]]
    assert ComponentLabels.of_seeded_region(mask.copy(), (10, 20), [(10, 20), (18, 25)]) is None  # x = width
    assert ComponentLabels.of_seeded_region(mask.copy(), (10, 20), [(10, 20), (17, 26)]) is None  # y = height


def test_a_seeded_component_is_8_connected():
    mask = np.zeros((6, 8), np.uint8)
    mask[1, 1] = mask[2, 2] = mask[3, 3] = 255  # a diagonal: one component under 8-connectivity
    seeded = ComponentLabels.of_seeded_region(mask, (0, 0), [(1, 1)])
    assert seeded is not None and seeded.stats.tolist() == [[1, 1, 3, 3, 3]]
