"""SapienCamera: the eye-in-hand camera of the world a sapien_arm created."""

from __future__ import annotations

from pydantic import Field

from uvs_core.errors import ConfigError
from uvs_core.records import Frame
from uvs_core.resources import Resources
from uvs_core.stages import CameraDriver, Needs

from .arm import WORLD_KEY
from .frame_stream import FrameStream
from .geometry.camera_spec import Intrinsics
from .rendered_image import RenderedImageConfig


class SapienCameraConfig(RenderedImageConfig):
    latency_s: float = Field(default=0.0, ge=0, le=1.0,
                             description="realtime mode only: frames stream from a capture "
                             "thread and each is delivered this long (sim time) after its capture, the frame rate "
                                         "unchanged; its timestamp stays the capture time")
    timeout_s: float = Field(default=5.0, gt=0,
                             description="realtime mode: how long read() waits for a delayed frame")


class SapienCamera(CameraDriver[SapienCameraConfig]):
    """Renders the shared SAPIEN world from the arm's `camera_optical` link: grey uint8 (H, W)
    images with pinhole intrinsics fx = fy = focal_px, cx = W/2, cy = H/2 (pixel-centre
    convention). The true intrinsics are on the world (`world.intrinsics`) for scoring only."""

    name = "sapien_camera"
    needs = (Needs("arm", types=("sapien_arm",), why="it renders the simulated world that sapien_arm creates"),)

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
        return self._require_connected(self.world)

    def offload_rendering(self) -> None:
        """Render in a child process from now on, unless render_process is 'never'."""
        self.config.offload_on(self._require_world())

    def read(self) -> Frame:
        """Render the current state: Frame(image (H, W) uint8 grey, timestamp = sim time of capture, seq).

        In realtime mode with latency_s > 0: the newest frame captured at least latency_s ago
        (see frame_stream.py).
        """
        world = self._require_world()
        if world.physics_thread.running and self.config.latency_s > 0:
            if self._stream is None:
                self._stream = FrameStream(world, self.config.latency_s, self.config.timeout_s)
            image, captured = self._stream.read()
        else:
            image, captured = world.render()
        self._seq += 1
        return Frame(image=image, timestamp=captured, seq=self._seq)
