"""Faults that change a frame's pixels: pixel noise, brightness steps and blur, and the base
class the scene overlays (overlays.py) share with them.

Each fault is asked once per delivered frame whether it acts on it (`acts`, which also moves
its own state on: a step starting, a blur's frames counting down) and, if so, paints the
float32 working image (`paint`). `t` is the frame's time, s after the run's first frame.
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from . import image_ops
from .config import BlurFaults, BrightnessFaults, FaultOptions, NoiseFaults
from .frame_time import reached


class ImageFault:
    name: ClassVar[str]  # the option's name in faults.camera, and the counter's

    def __init__(self, options: FaultOptions, rng: np.random.Generator):
        self.options, self.rng = options, rng

    def acts(self, t: float, raw: np.ndarray) -> bool:
        """Whether this fault changes the frame captured at t (raw: its uint8 image)."""
        raise NotImplementedError

    def paint(self, image: np.ndarray, t: float) -> np.ndarray:
        """The working image with this fault applied (may change `image` in place)."""
        raise NotImplementedError


class PixelNoise(ImageFault):
    name = "noise"
    options: NoiseFaults

    def acts(self, t: float, raw: np.ndarray) -> bool:
        return True

    def paint(self, image: np.ndarray, t: float) -> np.ndarray:
        return image_ops.add_gaussian_noise(image, self.options.sigma, self.rng)


class BrightnessStep(ImageFault):
    name = "brightness"
    options: BrightnessFaults

    def __init__(self, options: BrightnessFaults, rng: np.random.Generator):
        super().__init__(options, rng)
        self.until: float | None = None

    def acts(self, t: float, raw: np.ndarray) -> bool:
        if self.until is not None and reached(t, self.until):
            self.until = None
        if self.until is None and self.rng.random() < self.options.rate:
            self.until = t + self.options.duration_s
        return self.until is not None

    def paint(self, image: np.ndarray, t: float) -> np.ndarray:
        return image_ops.gain_offset(image, self.options.gain, self.options.offset)


class Blur(ImageFault):
    name = "blur"
    options: BlurFaults

    def __init__(self, options: BlurFaults, rng: np.random.Generator):
        super().__init__(options, rng)
        self.frames_left = 0

    def acts(self, t: float, raw: np.ndarray) -> bool:
        if self.frames_left == 0 and self.rng.random() < self.options.rate:
            self.frames_left = self.options.frames
        if self.frames_left == 0:
            return False
        self.frames_left -= 1
        return True

    def paint(self, image: np.ndarray, t: float) -> np.ndarray:
        return image_ops.gaussian_blur(image, self.options.sigma_px)
