"""The `faults.camera` block of a pipeline: one option per fault, each off by default and turned
on by one value (a rate, a size or a duration), e.g. `--set faults.camera.drop.rate=0.1`.

Times (`start_s`, `duration_s`) are seconds on the pipeline clock, the frames' timestamps,
counted from the run's first frame (the goal image); rates are per frame the camera delivers.
"""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationInfo, field_validator


class FaultOptions(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    @property
    def on(self) -> bool:
        raise NotImplementedError


class DropFaults(FaultOptions):
    """Dropped frames: no new frame this period; the previous frame is delivered again, with its
    seq and timestamp (a reader sees that nothing new arrived)."""

    rate: float = Field(default=0.0, ge=0, le=1, description="fraction of reads that deliver no new frame (0: off)")

    @property
    def on(self) -> bool:
        return self.rate > 0


class FreezeFaults(FaultOptions):
    """Frozen frames: a stuck sensor repeats its last image with a new seq and timestamp."""

    rate: float = Field(default=0.0, ge=0, le=1, description="per frame, the chance that the sensor freezes (0: off)")
    frames: int = Field(default=5, ge=1, description="frames each freeze lasts: the old image, stamped as new")

    @property
    def on(self) -> bool:
        return self.rate > 0


class LatencyFaults(FaultOptions):
    """Latency spikes: for a while every frame arrives delay_s late. The frame delivered is the
    newest one captured at least delay_s before now, with its true capture time as timestamp;
    until one newer than the last delivered frame exists, the last one is delivered again."""

    rate: float = Field(default=0.0, ge=0, le=1,
                        description="per frame outside a spike, the chance that one starts (0: off)")
    delay_s: float = Field(default=0.1, gt=0, le=5, description="how late each frame arrives during a spike, s")
    duration_s: float = Field(default=0.5, gt=0,
                              description="how long each spike lasts, s; afterwards the newest frame "
                              "is delivered at once (the frames in between are never seen)")

    @property
    def on(self) -> bool:
        return self.rate > 0


class NoiseFaults(FaultOptions):
    """Pixel noise: independent Gaussian noise on every pixel of every frame."""

    sigma: float = Field(default=0.0, ge=0, le=255, description="standard deviation, grey levels (0: off)")

    @property
    def on(self) -> bool:
        return self.sigma > 0


class BrightnessFaults(FaultOptions):
    """Brightness steps: at random times the image becomes gain * image + offset for a while (a
    lamp switched, an auto-exposure jump)."""

    rate: float = Field(default=0.0, ge=0, le=1,
                        description="per frame outside a step, the chance that one starts (0: off)")
    gain: float = Field(default=0.6, ge=0, le=10, description="multiplies every grey level during a step")
    offset: float = Field(default=0.0, ge=-255, le=255, description="added to every grey level during a step")
    duration_s: float = Field(default=1.0, gt=0, description="how long each step lasts, s")

    @property
    def on(self) -> bool:
        return self.rate > 0


class BlurFaults(FaultOptions):
    """Blur: at random times a Gaussian blur (defocus, motion) for a number of frames."""

    rate: float = Field(default=0.0, ge=0, le=1,
                        description="per frame outside a blur, the chance that one starts (0: off)")
    sigma_px: float = Field(default=2.0, gt=0, le=50, description="standard deviation of the Gaussian blur, px")
    frames: int = Field(default=5, ge=1, description="frames each blur lasts")

    @property
    def on(self) -> bool:
        return self.rate > 0


class OccluderFaults(FaultOptions):
    """An occluder (a dark disc or rectangle) moving across one or more dots. When it starts, the
    bright dots of the camera's image are found (threshold + connected components) and each of
    `dots` of them, chosen at random, gets an occluder that enters over 10 % of the duration,
    crosses the dot slowly while hiding it fully for 80 %, and leaves over the last 10 %."""

    duration_s: float = Field(default=0.0, ge=0, description="how long the occluder is in view, s (0: off)")
    start_s: float = Field(default=3.0, ge=0, description="when it appears, s after the run's first frame (the goal "
                           "image; the servo loop starts after the goal and the exploratory moves)")
    dots: int = Field(default=1, ge=1, description="how many dots, chosen at random, each get an occluder")
    shape: Literal["disc", "rectangle"] = Field(default="disc", description="disc, or an axis-aligned rectangle")
    size_px: float = Field(default=60.0, gt=0,
                           description="the disc's diameter or the rectangle's width, px; must exceed "
                           "the dot's size for the dot to be hidden")
    height_px: float | None = Field(default=None, gt=0, description="the rectangle's height, px (default: size_px)")
    grey: int = Field(default=0, ge=0, le=255, description="grey level of the occluder (0: black)")

    @property
    def on(self) -> bool:
        return self.duration_s > 0

    @field_validator("height_px")
    @classmethod
    def _height_for_rectangle(cls, height_px, info: ValidationInfo):
        if height_px is not None and info.data.get("shape") != "rectangle":
            raise ValueError("height_px is for shape: rectangle only")
        return height_px


class DistractorFaults(FaultOptions):
    """An extra bright blob (a lamp, a reflection): a disc placed at random when it appears, on the
    image border (half of it in view) or inside the image away from the dots; static, or moving
    (along its border, or bouncing off the image edges)."""

    radius_px: float = Field(default=0.0, ge=0, le=1000, description="the blob's radius, px (0: off)")
    grey: int = Field(default=255, ge=0, le=255, description="grey level of the blob")
    place: Literal["border", "inside"] = Field(default="border", description="centred on the image border, or inside")
    speed_px_s: float = Field(default=0.0, ge=0, description="speed of its motion, px/s (0: static)")
    start_s: float = Field(default=0.0, ge=0, description="when it appears, s after the run's first frame")
    duration_s: float | None = Field(default=None, gt=0,
                                     description="how long it stays, s (null: to the end of the run)")

    @property
    def on(self) -> bool:
        return self.radius_px > 0


class CameraFaultsConfig(FaultOptions):
    """Faults injected into the camera's frames, drawn from schedule.seed (see docs/faults.md).
    Each applies to every frame the camera delivers, the goal image and the exploratory moves'
    frames included."""

    drop: DropFaults = DropFaults()
    freeze: FreezeFaults = FreezeFaults()
    latency: LatencyFaults = LatencyFaults()
    noise: NoiseFaults = NoiseFaults()
    brightness: BrightnessFaults = BrightnessFaults()
    blur: BlurFaults = BlurFaults()
    occluder: OccluderFaults = OccluderFaults()
    distractor: DistractorFaults = DistractorFaults()

    @property
    def active(self) -> list[str]:
        """Names of the faults that are on, in the order above."""
        return [name for name in type(self).model_fields if getattr(self, name).on]

    @property
    def on(self) -> bool:
        return bool(self.active)
