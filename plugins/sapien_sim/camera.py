"""SapienCamera: the eye-in-hand camera of the world a sapien_arm created."""

from __future__ import annotations

from typing import Literal

from pydantic import Field, model_validator

from uvs_core.errors import ConfigError, DeviceError
from uvs_core.records import Frame
from uvs_core.resources import Resources
from uvs_core.stages import CameraDriver, Needs, StageConfig

from .arm import WORLD_KEY
from .frame_stream import FrameStream
from .truth import Intrinsics


class RenderedImageConfig(StageConfig):
    """The image a simulated camera renders (shared by sapien_camera and sapien_mirror_camera)."""

    width: int = Field(default=640, ge=16, le=4096, description="image width, px")
    height: int = Field(default=480, ge=16, le=4096, description="image height, px")
    focal_px: float = Field(default=600.0, gt=0, description="focal length fx = fy, px")
    supersample: int = Field(default=2, ge=1, le=4, description="render k*W x k*H and box-filter down: anti-aliasing "
                             "(2: ~0.016 px centroid noise at ~40 ms a frame on a CPU; 1: ~0.04 px, ~8 ms)")
    near_m: float = Field(default=0.01, gt=0, description="near clipping distance, m")
    far_m: float = Field(default=10.0, gt=0, description="far clipping distance, m")
    render_process: Literal["auto", "always", "never"] = Field(default=
        "auto", description="render in a child process: 'auto' in the realtime schedule (SAPIEN keeps the GIL "
        "for a whole render, 10-45 ms, which would stall the controller thread), 'always', or 'never'")

    @model_validator(mode="after")
    def _near_before_far(self):
        if self.near_m >= self.far_m:
            raise ValueError(f"near_m ({self.near_m}) must be less than far_m ({self.far_m})")
        return self

    @property
    def intrinsics(self) -> Intrinsics:
        return Intrinsics(self.width, self.height, self.focal_px, self.focal_px)

    def mount_on(self, world) -> None:
        """Mount this camera on a SimWorld's optical-frame link."""
        world.mount_camera(self.intrinsics, self.supersample, self.near_m, self.far_m)
        if self.render_process == "always":
            world.offload_rendering()

    def offload_on(self, world) -> None:
        """The schedule asks for renders that do not hold this process's GIL (see OffloadableRendering)."""
        if self.render_process != "never":
            world.offload_rendering()


class SapienCamera(CameraDriver):
    """Renders the shared SAPIEN world from the arm's `camera_optical` link: grey uint8 (H, W)
    images with pinhole intrinsics fx = fy = focal_px, cx = W/2, cy = H/2 (pixel-centre
    convention). The true intrinsics are on the world (`world.intrinsics`) for scoring only."""

    name = "sapien_camera"
    needs = (Needs("arm", types=("sapien_arm",), why="it renders the simulated world that sapien_arm creates"),)

    class Config(RenderedImageConfig):
        latency_s: float = Field(default=0.0, ge=0, le=1.0,
                                 description="realtime mode only: frames stream from a capture "
                                 "thread and each is delivered this long (sim time) after its capture, the frame rate "
                                             "unchanged; its timestamp stays the capture time")
        timeout_s: float = Field(default=5.0, gt=0,
                                 description="realtime mode: how long read() waits for a delayed frame")

    def __init__(self, config=None):
        super().__init__(config)
        self.world = None
        self._stream = None  # FrameStream, in realtime with latency
        self._seq = 0

    def _connect(self, resources: Resources) -> None:
        world = resources.get(WORLD_KEY)
        if world is None:
            raise ConfigError.at("camera.type", "sapien_camera needs arm type sapien_arm (connect the arm first: it "
                                 "creates the simulated world the camera renders)")
        self.config.mount_on(world)
        self.world = world

    def _close(self) -> None:
        if self._stream is not None:
            self._stream.close()
        self.world, self._stream = None, None

    @property
    def intrinsics(self) -> Intrinsics:
        """True intrinsics (ground truth; uncalibrated stages must not use them)."""
        return self._require_world().intrinsics

    def _require_world(self):
        if self.world is None:
            raise DeviceError("sapien_camera: not connected; call connect() first")
        return self.world

    def offload_rendering(self) -> None:
        """Render in a child process from now on, unless render_process is 'never'."""
        self.config.offload_on(self._require_world())

    def read(self) -> Frame:
        """Render the current state: Frame(image (H, W) uint8 grey, timestamp = sim time of capture, seq).

        In realtime mode with latency_s > 0: the newest frame captured at least latency_s ago
        (see frame_stream.py).
        """
        world = self._require_world()
        if world.realtime.running and self.config.latency_s > 0:
            if self._stream is None:
                self._stream = FrameStream(world, self.config.latency_s, self.config.timeout_s)
            image, captured = self._stream.read()
        else:
            image, captured = world.render()
        self._seq += 1
        return Frame(image=image, timestamp=captured, seq=self._seq)
