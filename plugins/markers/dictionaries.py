"""The marker dictionaries of cv2.aruco by their names in a pipeline file, and marker bitmaps."""

from __future__ import annotations

from functools import lru_cache
from typing import Literal, get_args

import cv2
import numpy as np

DictionaryName = Literal[
    "apriltag_16h5", "apriltag_25h9", "apriltag_36h10", "apriltag_36h11", "aruco_mip_36h12", "aruco_original",
    "aruco_4x4_50", "aruco_4x4_100", "aruco_4x4_250", "aruco_4x4_1000",
    "aruco_5x5_50", "aruco_5x5_100", "aruco_5x5_250", "aruco_5x5_1000",
    "aruco_6x6_50", "aruco_6x6_100", "aruco_6x6_250", "aruco_6x6_1000",
    "aruco_7x7_50", "aruco_7x7_100", "aruco_7x7_250", "aruco_7x7_1000",
]
DICTIONARY_NAMES: tuple[str, ...] = get_args(DictionaryName)


def _cv2_constant(name: str) -> int:
    """apriltag_36h11 -> cv2.aruco.DICT_APRILTAG_36h11, aruco_4x4_50 -> DICT_4X4_50."""
    if name.startswith("aruco_") and name[6].isdigit():
        return getattr(cv2.aruco, "DICT_" + name[6:].upper())
    return getattr(cv2.aruco, "DICT_" + name.upper())


@lru_cache(maxsize=None)
def dictionary(name: str) -> cv2.aruco.Dictionary:
    """The cv2.aruco dictionary called `name` (one of DICTIONARY_NAMES)."""
    return cv2.aruco.getPredefinedDictionary(_cv2_constant(name))


def marker_count(name: str) -> int:
    """How many markers (ids 0 .. count - 1) the dictionary holds."""
    return int(dictionary(name).bytesList.shape[0])


def marker_cells(name: str) -> int:
    """Side of a marker in cells, its one-cell black border included (36h11: 6 + 2 = 8)."""
    return int(dictionary(name).markerSize) + 2


def marker_bits(name: str, marker_id: int) -> np.ndarray:
    """The marker's cells (cells, cells) bool, True where white, border included; row 0 is the
    printed marker's top, column 0 its left (corner 0 is the top-left corner of cell (0, 0))."""
    cells = marker_cells(name)
    image = cv2.aruco.generateImageMarker(dictionary(name), int(marker_id), cells)
    return image > 127
