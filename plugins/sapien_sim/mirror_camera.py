"""SapienMirrorCamera: a simulated eye-in-hand camera that follows an arm outside the simulator.

For hardware-in-the-loop runs: the arm is a real driver (e.g. serial_arm talking to the arm
emulator), and the camera is a SAPIEN world of its own, kinematic only (physics never steps),
in which the simulated robot is put wherever the real arm reports it is before each picture.
The visual loop then closes through the real driver: commands go out over its link, the joints
move with the device's own dynamics, and the image shows the result.
"""

from __future__ import annotations

import numpy as np
from pydantic import Field

from uvs_core.errors import ConfigError, DeviceError
from uvs_core.records import Frame
from uvs_core.resources import Resources
from uvs_core.stages import ArmDriver, CameraDriver

from .geometry.world_config import WorldConfig
from .rendered_image import RenderedImageConfig

ARM_KEY = "arm"  # where RunSession shares the pipeline's connected arm


class SapienMirrorCameraConfig(RenderedImageConfig):
    world: WorldConfig = Field(default_factory=WorldConfig, description="the simulated robot, board and "
                               "dots (as sapien_arm's world:); its URDF must have the real arm's joints")


class SapienMirrorCamera(CameraDriver[SapienMirrorCameraConfig]):
    """Renders a kinematic SAPIEN copy of the pipeline's arm, placed at the joint positions the
    arm reports at each read(): grey uint8 (H, W) images from the URDF's `camera_link`, with
    pinhole intrinsics fx = fy = focal_px, cx = W/2, cy = H/2 (like sapien_camera).

    A frame's timestamp is the timestamp of the joint state it was rendered at (time.monotonic()
    for serial_arm: the clock of the realtime schedule on hardware), so the schedule pairs it
    with the joint state the image really shows.

    The arm is read from the camera's thread: its driver must allow calls from two threads
    (serial_arm serialises its requests). The world has no ground truth for the run record:
    the arm, not the simulator, is the pipeline's arm.
    """

    name = "sapien_mirror_camera"

    def __init__(self, config=None):
        super().__init__(config)
        self.world = None
        self.arm: ArmDriver | None = None
        self._seq = 0

    def _connect(self, resources: Resources) -> None:
        arm = resources.get(ARM_KEY)
        if arm is None:
            raise ConfigError.at("camera.type", f"{self.name} renders the pipeline's arm where it is, but no arm was "
                                 f"shared under resources {ARM_KEY!r} (uvs run shares it; elsewhere put the "
                                 "connected ArmDriver there before connecting the camera)")
        from .world import SimWorld  # keeps plugin import light

        world = SimWorld(self.config.world, options_key="camera.world")
        try:
            if arm.n_joints != world.n:
                raise ConfigError.at("camera.world.urdf", f"{world.geometry.urdf_file.name} has {world.n} joints to "
                                     f"{self.config.world.camera_link!r}, but arm type {arm.name!r} has "
                                     f"{arm.n_joints}; give a URDF of the real arm")
            self.config.mount_on(world)
        except BaseException:
            world.close()
            raise
        self.world, self.arm = world, arm

    def _close(self) -> None:
        if self.world is not None:
            self.world.close()
        self.world, self.arm = None, None

    def offload_rendering(self) -> None:
        """Render in a child process from now on, unless render_process is 'never'."""
        self.config.offload_on(self._require_connected(self.world))

    def read(self) -> Frame:
        """Read the arm's joint state, place the simulated robot there and render it."""
        world, arm = self._require_connected(self.world), self._require_connected(self.arm)
        state = arm.read_state()
        try:
            world.place(state.q)
        except ValueError:
            raise DeviceError(f"{self.name}: arm type {arm.name!r} reports q = "
                              f"{np.round(state.q, 4).tolist()} rad, outside the URDF's joint limits "
                              f"[{world.lower.tolist()}, {world.upper.tolist()}]") from None
        image, _ = world.render()
        self._seq += 1
        return Frame(image=image, timestamp=state.timestamp, seq=self._seq)
