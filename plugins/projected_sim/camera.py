"""ProjectedCamera: the eye-in-hand camera of a projected_arm's world, without rendering. Each
frame carries the dots as white_blobs would measure them on sapien_camera's image: the projected
discs' area centroids, plus the measurement error fitted to rendered frames, with white_blobs'
visibility rules (optics.py, error_model.py); projected_points reads them."""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field, model_validator

from uvs_core.context import RunContext
from uvs_core.errors import ConfigError
from uvs_core.records import Frame
from uvs_core.resources import Resources
from uvs_core.stages import CameraDriver, Needs

from ..sapien_sim.frame_stream import FrameStream
from ..sapien_sim.geometry.camera_spec import Intrinsics
from ..sapien_sim.geometry.projection import DotTarget
from ..sapien_sim.rendered_image import RenderedImageConfig
from . import frame_codec
from .arm import WORLD_KEY
from .error_model import FeatureErrorModel, NoiseField, dot_descriptors
from .optics import dot_images, visibility

FITTED_SUPERSAMPLE = 2  # the error model was fitted to sapien_camera frames rendered so


class ProjectedCameraConfig(RenderedImageConfig):
    """sapien_camera's options, and how the projected points are measured."""

    latency_s: float = Field(default=0.0, ge=0, le=1.0, description="realtime mode only: each frame is "
                             "delivered this long (sim time) after its capture, as sapien_camera's")
    timeout_s: float = Field(default=5.0, gt=0, description="realtime mode: how long read() waits for a "
                                                            "delayed frame")
    error_model: Literal["fitted", "none"] = Field(default="fitted", description="'fitted': white_blobs' "
                                                   "error on rendered frames (feature_error.json), drawn from "
                                                   "schedule.seed; 'none': the exact disc centroids")

    @model_validator(mode="after")
    def _fitted_supersample(self):
        if self.error_model == "fitted" and self.supersample != FITTED_SUPERSAMPLE:
            raise ValueError(f"error_model 'fitted' was fitted to frames rendered with supersample "
                             f"{FITTED_SUPERSAMPLE}, got supersample {self.supersample}: refit it "
                             "(benchmarks/fit_feature_error.py) or give error_model: none")
        return self


class ProjectedCamera(CameraDriver[ProjectedCameraConfig]):
    """sapien_camera's pinhole (the same options) on a projected_arm's world. read() returns a
    Frame whose (H, W) uint8 image holds the frame's measured points (frame_codec.py), stamped
    with the sim time of capture; in realtime with latency_s > 0 frames stream with latency as
    sapien_camera's do."""

    name = "projected_camera"
    needs = (Needs("arm", types=("projected_arm",), why="it projects the world that projected_arm creates"),)

    def __init__(self, config=None):
        super().__init__(config)
        self.world = None
        self._stream = None
        self._seq = 0
        self._model = FeatureErrorModel.load() if self.config.error_model == "fitted" else None
        self._field: NoiseField | None = None

    def _connect(self, resources: Resources) -> None:
        world = resources.get(WORLD_KEY)
        if world is None:
            raise ConfigError.at("camera.type", "projected_camera needs arm type projected_arm (connect the arm "
                                 "first: it creates the world the camera projects)")
        world.mount_camera(self.config.camera_spec)
        world.render_hook = self.capture
        self.world = world

    def _close(self) -> None:
        if self._stream is not None:
            self._stream.close()
        self.world, self._stream = None, None

    def start_run(self, context: RunContext) -> None:
        super().start_run(context)
        self._field = None  # drawn afresh from this run's generator

    @property
    def intrinsics(self) -> Intrinsics:
        """True intrinsics (ground truth; uncalibrated stages must not use them)."""
        return self._require_connected(self.world).intrinsics

    def measure(self, q: np.ndarray, target: DotTarget | None = None) -> tuple[np.ndarray, np.ndarray, str | None]:
        """What white_blobs would report at joint positions q (n,) of `target` (default: the
        world's now): f (8,) px (NaN where lost), valid (4,) and the lost reason."""
        world = self._require_connected(self.world)
        images = dot_images(world.truth, q, target)
        seen = visibility(images, self.config.camera_spec)
        points = images.centroid.copy()
        if self._model is not None:
            if self._field is None:
                self._field = self._model.field(self.context.rng, len(points))
            descriptors = dot_descriptors(images, self.config.intrinsics)
            shown = np.where(np.isfinite(points), points, 0.0)
            error = self._model.bias(shown, descriptors) + self._model.sigma(descriptors)[:, None] * self._field(shown)
            points = points + error
        points[~seen.valid] = np.nan
        return points.reshape(-1), seen.valid, seen.lost_reason

    def capture(self) -> tuple[np.ndarray, float]:
        """The frame's image (the encoded measurement) and its capture sim time."""
        world = self._require_connected(self.world)
        with world.lock:  # the board where it was at capture (the physics thread may move it meanwhile)
            q, captured, target = world.joint_positions(), world.sim_time, world.truth.target
        f, valid, reason = self.measure(q, target)
        intrinsics = self.config.intrinsics
        return frame_codec.encode(f, valid, reason, intrinsics.width, intrinsics.height), captured

    def read(self) -> Frame:
        world = self._require_connected(self.world)
        if world.physics_thread.running and self.config.latency_s > 0:
            if self._stream is None:
                self._stream = FrameStream(world, self.config.latency_s, self.config.timeout_s)
            image, captured = self._stream.read()
        else:
            image, captured = self.capture()
        self._seq += 1
        return Frame(image=image, timestamp=captured, seq=self._seq)
