"""The marker target: one fiducial marker (AprilTag / ArUco) printed with a white margin on the
board, its 4 corners the target's points (no SAPIEN import).

Its pattern comes from cv2.aruco's dictionary when the world is built (no bitmap is stored). In
the desired view (image x along board -y, image y along board -x, scenario.py) the marker reads
upright: its corner 0 (top-left as printed) top-left on screen, then 1 top-right, 2 bottom-right,
3 bottom-left, the order of the `markers` extractor's feature vector.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydantic import Field, model_validator

from uvs_core.stages import StageConfig

from .projection import DotTarget

# Heights of the printed layers' top faces above the board, m: the white margin, the black
# square over it, the white cells over that. Steps of 0.03 mm: far above the depth buffer's
# resolution at 1 m (~4 um), far below a pixel's footprint (~0.8 mm at 0.5 m).
MARGIN_TOP_M, BLACK_TOP_M, CELLS_TOP_M = 0.03e-3, 0.06e-3, 0.09e-3
LAYER_HALF_THICKNESS_M = 0.01e-3


class MarkerTargetConfig(StageConfig):
    dictionary: str = Field(default="apriltag_36h11", description="cv2.aruco dictionary of the marker (the names "
                            "of the markers extractor's `dictionary`)")
    id: int = Field(default=0, ge=0, description="the marker's id in its dictionary")
    size_m: float = Field(default=0.10, gt=0, description="side of the marker's black square (its corners are the "
                          "target's points), m; 0.10: the corners where the dots' centres are")
    margin_cells: float = Field(default=1.0, ge=0.5, description="white margin around the black square, in cells")
    yaw_deg: float = Field(default=0.0, ge=-45.0, le=45.0, description="the marker turned on the board about its "
                           "centre, deg: a few degrees keep its edges off the pixel grid, where a rendered straight "
                           "edge moves in 1/supersample px steps (a real camera's does not)")

    @model_validator(mode="after")
    def _marker_exists(self):
        from ...markers.dictionaries import DICTIONARY_NAMES, marker_count
        if self.dictionary not in DICTIONARY_NAMES:
            raise ValueError(f"unknown dictionary {self.dictionary!r}; one of: {', '.join(DICTIONARY_NAMES)}")
        if self.id >= marker_count(self.dictionary):
            raise ValueError(f"id {self.id} is not in {self.dictionary} (ids 0 to {marker_count(self.dictionary) - 1})")
        return self


@dataclass(frozen=True)
class Patch:
    """A flat rectangle of the print in the board frame: centre (x, y), half sizes, top height, white or not."""

    centre: tuple[float, float]
    half: tuple[float, float]  # along the marker's own axes, which are turned by yaw_deg
    top_m: float
    white: bool


def marker_corners_local(config: MarkerTargetConfig) -> np.ndarray:
    """Corners 0-3 of the black square (4, 3) in the board frame, m, on its top face."""
    h = config.size_m / 2
    square = np.array([[h, h], [h, -h], [-h, -h], [-h, h]]) @ yaw(config).T
    return np.column_stack([square, np.full(4, BLACK_TOP_M)])


def yaw(config: MarkerTargetConfig) -> np.ndarray:
    """The marker's turn on the board (2, 2)."""
    a = np.radians(config.yaw_deg)
    return np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])


def marker_target(board_pose: np.ndarray, config: MarkerTargetConfig) -> DotTarget:
    """The 4 corners as the target's points (radii 0: a corner has no extent)."""
    world = marker_corners_local(config) @ board_pose[:3, :3].T + board_pose[:3, 3]
    return DotTarget(world, np.zeros(4), np.array(board_pose, float))


def marker_patches(config: MarkerTargetConfig) -> list[Patch]:
    """The print as rectangles: the margin, the black square, and each row's runs of white cells.
    Cell (r, c) (row 0 the printed top) covers board x in [h - (r + 1) s, h - r s] and y in
    [h - (c + 1) s, h - c s], h half the square's side, s the cell."""
    from ...markers.dictionaries import marker_bits
    bits = marker_bits(config.dictionary, config.id)
    cells = bits.shape[0]
    s, h = config.size_m / cells, config.size_m / 2
    outer = h + config.margin_cells * s
    patches = [Patch((0.0, 0.0), (outer, outer), MARGIN_TOP_M, True), Patch((0.0, 0.0), (h, h), BLACK_TOP_M, False)]
    for r in range(cells):
        c = 0
        while c < cells:
            if not bits[r, c]:
                c += 1
                continue
            end = c
            while end < cells and bits[r, end]:
                end += 1
            x, y = yaw(config) @ (h - (r + 0.5) * s, h - (c + end) / 2 * s)
            patches.append(Patch((float(x), float(y)), (s / 2, (end - c) * s / 2), CELLS_TOP_M, True))
            c = end
    return patches
