"""From a frame to a feature sample: the one place frames are measured, while servoing and at rest.

While servoing (`sample`): a frame already measured is skipped (a camera with no new frame this
period hands out its last one again); the frame goes to the video and the observer; its
features get the injected faults and pass the outlier gate; the sample is paired with the
joints at the frame's capture time and says whether its image repeats the frame before, bit for
bit (a frozen sensor, or a scene that did not move).

At rest (`measure_at_rest`, for the goal image and the exploratory moves in task.py): the
features of the frame with the joint state read after it, no faults or gate.

The two keep their own last image: a rest measurement never makes a servo frame look frozen.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ..config.model import PipelineConfig
from ..context import seeded_rng
from ..faults.feature_outliers import FeatureFaults
from ..records import Features, Frame, JacobianEstimate, JointState
from ..stages import FeatureExtractor
from .outlier_gate import OutlierGate
from .recorder import RunObserver
from .servo import FeatureSample
from .timing import SectionTimer
from .video import FrameVideo


class LastImage:
    """The pixels of the last frame measured (a copy: a camera may fill the same buffer each frame)."""

    def __init__(self):
        self._image: np.ndarray | None = None

    def repeated_by(self, frame: Frame) -> bool:
        """Whether `frame`'s pixels are the last image's, bit for bit."""
        return self._image is not None and np.array_equal(frame.image, self._image)

    def keep(self, frame: Frame) -> None:
        self._image = frame.image.copy()


class FeatureSampler:
    def __init__(self, features: FeatureExtractor, config: PipelineConfig, timer: SectionTimer,
                 video: FrameVideo | None = None, observer: RunObserver | None = None):
        self.features, self.timer, self.video, self.observer = features, timer, video, observer
        self.faults = FeatureFaults(config.faults, seeded_rng(config.schedule.seed, "faults"))
        schedule = config.schedule
        self.gate = OutlierGate(schedule.outlier_gate_px, schedule.outlier_gate_motion_ratio) \
            if schedule.outlier_gate_px is not None else None
        self.frames_repeated = 0  # frames the camera handed out again (no new frame that period)
        self.rest_image = LastImage()
        self._servo_image = LastImage()
        self._last_frame_seq: int | None = None

    @property
    def outliers_gated(self) -> int:
        return self.gate.rejected if self.gate is not None else 0

    def sample(self, frame: Frame, joints_at: Callable[[float], JointState],
               estimate: JacobianEstimate | None) -> FeatureSample | None:
        """The frame's sample, paired with joints_at(its capture time), the outlier gate
        predicting from `estimate`; None for a frame already measured, so that the last sample
        stays paired with its own capture-time joints instead of an old image with a new joint state."""
        repeat = frame.seq == self._last_frame_seq
        self._last_frame_seq = frame.seq
        self.frames_repeated += int(repeat)
        if repeat:
            return None
        joints = joints_at(frame.timestamp)
        if self.video is not None:
            self.video.write(frame.image, frame.timestamp)
        if self.observer is not None:
            self.observer.frame(frame)
        with self.timer.section("features"):
            features = self.features.extract(frame)
        if self.faults.active:
            features = self.faults.apply(features)
        same_image = self._servo_image.repeated_by(frame)
        self._servo_image.keep(frame)
        sample = FeatureSample(features, joints, same_image)
        return self.gate.check(sample, estimate) if self.gate is not None else sample

    def measure_at_rest(self, frame: Frame) -> Features:
        """The frame's features for an arm at rest."""
        self.rest_image.keep(frame)
        return self.features.extract(frame)

    def restart(self) -> None:
        """After a pause (a re-probe): the gate forgets its last sample, the arm moved meanwhile."""
        if self.gate is not None:
            self.gate.reset()
