"""Options of the white_blobs feature extractor."""

from __future__ import annotations

from typing import Annotated, Literal, Union

from pydantic import Field, model_validator

from uvs_core.stages import StageConfig


class WhiteBlobsConfig(StageConfig):
    """Options of `WhiteBlobs`; unknown keys are errors.

    The defaults suit the project's simulator: white discs (grey ~255) on a dark board
    (grey ~25), dot 1 with ~1.5x the radius (~2.25x the area) of dots 2..N, a few to a few
    tens of pixels in radius.
    """

    count: int = Field(default=4, ge=1, le=64, description=(
        "Number of dots N on the target; the feature vector has 2N entries [u1, v1, ..., uN, vN]."))
    threshold: Union[Literal["otsu"], Annotated[int, Field(ge=0, le=254)]] = Field(default="otsu", description=(
        "Grey level (0-254) above which a pixel is foreground, or 'otsu' to choose it per frame "
        "with Otsu's method (raised to at least background + min_contrast, see there)."))
    min_contrast: int = Field(default=40, ge=1, le=255, description=(
        "With threshold='otsu': the threshold is at least the image's median grey level plus this, "
        "so that a frame without dots (where Otsu would split the noise) yields no blobs."))
    min_area_px: int = Field(default=6, ge=1, description=(
        "Smallest blob, in foreground pixels; smaller components are noise and ignored."))
    max_area_px: int = Field(default=50_000, ge=1, description=(
        "Largest blob, in foreground pixels; larger components (bright background regions) are ignored."))
    min_fill_ratio: float = Field(default=0.5, gt=0.0, le=1.0, description=(
        "Smallest foreground area / bounding-box area (a disc has pi/4 = 0.785); rejects thin, "
        "hollow or irregular shapes (the cheap circularity test)."))
    max_aspect: float = Field(default=2.0, ge=1.0, description=(
        "Largest elongation, sqrt of the ratio of the principal second moments (1 for a disc, "
        "2 for a disc seen ~60 deg off-axis); rejects streaks and merged pairs of dots."))
    window_margin_px: int = Field(default=3, ge=2, le=32, description=(
        "The sub-pixel centroid is measured over the blob's bounding box grown by this many px: the "
        "foreground dilated by window_margin_px - 1 (to take the anti-aliased edge pixels) is "
        "weighted, the outer ring of the window estimates the local background."))
    border_margin_px: int = Field(default=2, ge=1, description=(
        "A blob with foreground pixels in the outer border_margin_px rows/columns of the image may be "
        "clipped: its centroid is biased, so its dot is reported lost. 1 catches blobs touching the "
        "edge; 2 (default) also keeps the anti-aliased edge pixels fully inside the image."))
    track_max_jump_px: float = Field(default=20.0, gt=0.0, description=(
        "Largest distance of a dot from where tracking expects it (its last position moved on at its "
        "last image velocity) between consecutive frames; keep it below half the smallest image "
        "distance between dots."))
    size_ratio_min: float = Field(default=1.5, gt=1.0, description=(
        "Labelling cue: the largest blob is dot 1 only if its integrated intensity (proportional to "
        "area for equally bright dots) is at least this many times that of the second largest."))
    size_ratio_max: float = Field(default=6.0, gt=1.0, description=(
        "Labelling cue: dot 1's integrated intensity is at most this many times the smallest dot's "
        "(the simulator's dots: ~2.25); a far larger blob (a lamp, a reflection) is not dot 1, which "
        "lets the N dots be picked out of a scene with more than N blobs."))
    track_in_windows: bool = Field(default=True, description=(
        "While all N dots are tracked, look for them only in windows around where tracking expects "
        "them (track_max_jump_px plus the dot's size), thresholded at the level of the last full-frame "
        "search; the full frame is searched to acquire or re-acquire, and whenever a window cannot "
        "stand in for it (a dot not found, a blob cut by a window's edge). false: search every frame."))
    min_angle_gap_deg: float = Field(default=5.0, ge=0.0, lt=180.0, description=(
        "Labelling cue: dots closer than this in polar angle about their common centroid cannot be "
        "ordered reliably, so the frame is not labelled."))

    @model_validator(mode="after")
    def _area_bounds_are_ordered(self):
        if self.min_area_px > self.max_area_px:
            raise ValueError(f"min_area_px ({self.min_area_px}) exceeds max_area_px ({self.max_area_px})")
        if self.size_ratio_min > self.size_ratio_max:
            raise ValueError(f"size_ratio_min ({self.size_ratio_min:g}) exceeds "
                             f"size_ratio_max ({self.size_ratio_max:g})")
        return self
