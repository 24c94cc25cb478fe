"""Options of the markers feature extractor."""

from __future__ import annotations

from pydantic import Field, ValidationInfo, field_validator

from uvs_core.stages import StageConfig

from .dictionaries import DictionaryName, marker_count


class MarkersConfig(StageConfig):
    """Options of `Markers`; unknown keys are errors. The feature vector holds the 4 corners of
    every marker in `ids`, in ascending id order, each marker's corners in the dictionary's order
    (0 top-left, 1 top-right, 2 bottom-right, 3 bottom-left of the printed marker)."""

    dictionary: DictionaryName = Field(default="apriltag_36h11", description=(
        "The cv2.aruco dictionary the markers are from: apriltag_36h11 (the AprilTag family labs print), "
        "other AprilTag families, or aruco_<bits>x<bits>_<count> / aruco_original / aruco_mip_36h12."))
    ids: list[int] = Field(default=[0], min_length=1, description=(
        "The ids of the target's markers (each once); the feature vector is 8 numbers per marker, "
        "[u, v] of its 4 corners, markers in ascending id order. Markers of other ids in view are ignored."))
    refine: bool = Field(default=True, description=(
        "Refine every corner to sub-pixel precision (the intersection of the 4 outer edges, each fitted "
        "to sub-pixel edge points); false: the detector's polygon corners (~0.9 px off)."))
    refine_window_cells: float = Field(default=0.5, gt=0.0, le=0.9, description=(
        "How far across each outer edge the refinement's profiles reach, in the marker's cells as imaged, "
        "clamped to [2, 10] px; the printed white margin must be at least this wide."))
    border_margin_px: int = Field(default=3, ge=0, le=64, description=(
        "A corner closer than this to the image border (or whose refinement window leaves the image) "
        "is reported lost: the marker may be cut by the border and its corner biased."))
    track_in_windows: bool = Field(default=True, description=(
        "While every marker is found, look for them next frame only in the box around their last corners "
        "grown by track_margin_px plus a quarter of the markers' size; the full frame is searched to "
        "acquire and whenever a marker is not found in the box."))
    track_margin_px: float = Field(default=20.0, gt=0.0, description=(
        "How far the markers may move between frames while tracked in a window, px."))

    @field_validator("ids")
    @classmethod
    def _ids_are_in_the_dictionary_and_unique(cls, ids: list[int], info: ValidationInfo) -> list[int]:
        name = info.data.get("dictionary")  # absent when the dictionary was refused: that error is enough
        count = marker_count(name) if name is not None else None
        wrong = [i for i in ids if count is not None and not 0 <= i < count]
        if wrong and count is not None:
            raise ValueError(f"ids {wrong} are not in {name} (ids 0 to {count - 1})")
        repeated = sorted({i for i in ids if ids.count(i) > 1})
        if repeated:
            raise ValueError(f"ids {repeated} are listed more than once (each marker is one set of 4 corners)")
        return ids

    @property
    def sorted_ids(self) -> list[int]:
        return sorted(self.ids)
