"""ProjectedWorld: the arm, target and camera of sapien_arm's world without a simulator or a
renderer, shared by ProjectedArm and ProjectedCamera through the pipeline's resources.

It offers what the SAPIEN drivers use of a SimWorld (joint state, commands, whole physics
steps, placement, ground truth, the realtime physics thread), so that projected_arm is
sapien_arm with this world underneath.
"""

from __future__ import annotations

import threading

import numpy as np

from uvs_core.errors import DeviceError
from uvs_core.records import GroundTruth

from ..sapien_sim.geometry.camera_spec import CameraSpec, Intrinsics
from ..sapien_sim.geometry.world_config import WorldConfig, WorldGeometry
from ..sapien_sim.physics_thread import PhysicsThread
from .drive import DriveModel, load_drive_model


class ProjectedWorld:
    """Joint vectors are (n,) float64 (float32 values, as an articulation holds them), rad, rad/s."""

    def __init__(self, config: WorldConfig | None = None, options_key: str = "arm.world"):
        self.config = config if config is not None else WorldConfig()
        self.closed = False
        self.geometry = WorldGeometry(self.config, options_key)
        self.lock = threading.RLock()
        self.dt = 1.0 / self.config.physics_rate_hz
        self.lower, self.upper = self.geometry.chain.lower, self.geometry.chain.upper
        self.n = self.geometry.chain.n
        self.drive = DriveModel(load_drive_model(self.config, options_key), self.lower, self.upper, self.dt)
        if self.drive.n != self.n:
            raise DeviceError(f"projected_arm: the drive model has {self.drive.n} joints, the URDF {self.n}")
        self.truth = self.geometry.truth_model()
        self.camera: CameraSpec | None = None
        self._steps = 0
        self._command = np.zeros(self.n)
        self.physics_thread = PhysicsThread(self)
        self.render_hook = None  # set by the camera: what render() returns (FrameStream calls it)

    # ----- state -------------------------------------------------------------------------------
    @property
    def sim_time(self) -> float:
        return self._steps * self.dt

    @property
    def steps(self) -> int:
        return self._steps

    @property
    def intrinsics(self) -> Intrinsics | None:
        return self.truth.intrinsics

    def joint_positions(self) -> np.ndarray:
        with self.lock:
            self._check_open()
            return self.drive.q.copy()

    def joint_velocities(self) -> np.ndarray:
        with self.lock:
            self._check_open()
            return self.drive.q_dot.copy()

    def set_command(self, u: np.ndarray) -> None:
        with self.lock:
            self._command = np.array(u, dtype=np.float64)

    def place(self, q: np.ndarray) -> None:
        """Put the arm at q (n,), rad, at rest, with zero command (ValueError outside the limits)."""
        q = np.asarray(q, dtype=np.float64)
        if q.shape != (self.n,) or not np.all(np.isfinite(q)):
            raise ValueError(f"place: expected {self.n} finite joint positions, got {q.tolist()}")
        if np.any(q < self.lower) or np.any(q > self.upper):
            raise ValueError(f"place: q={q.tolist()} outside the joint limits "
                             f"[{self.lower.tolist()}, {self.upper.tolist()}]")
        with self.lock:
            self._check_open()
            self._command = np.zeros(self.n)
            self.drive.place(q)

    def step(self, count: int = 1) -> None:
        """`count` physics steps under the command set (lockstep advances a control period at
        once; the realtime physics thread steps one at a time, so the camera sees every step)."""
        if count < 1:
            return
        with self.lock:
            self._check_open()
            self.drive.step(self._command, count)
            self._steps += count
            if self.geometry.target_moves:
                self.truth.target = self.geometry.target_at(self.sim_time)

    def _check_open(self) -> None:
        if self.closed:
            raise DeviceError("projected_arm: the simulated world is closed")

    # ----- camera ------------------------------------------------------------------------------
    def mount_camera(self, camera: CameraSpec) -> None:
        with self.lock:
            if self.camera is not None:
                raise DeviceError("projected_camera: this world already has a camera; one camera per projected_arm")
            self.camera = camera
            self.truth.intrinsics = camera.intrinsics

    def render(self):
        """The mounted camera's frame content now and its capture time (see ProjectedCamera)."""
        if self.render_hook is None:
            raise DeviceError("projected_camera: no camera mounted in this world")
        return self.render_hook()

    # ----- ground truth ------------------------------------------------------------------------
    def ground_truth(self) -> GroundTruth:
        """As SimWorld.ground_truth: pose, projections of the dot centres and Jacobian at q;
        extra: q, depths_m, intrinsics, sim_time (and, for a moving board, target_pose and
        target_image_velocity_px_s)."""
        with self.lock:
            q, t = self.joint_positions(), self.sim_time
        if self.truth.intrinsics is None:
            raise DeviceError("projected_arm: ground truth needs the camera's intrinsics; connect a projected_camera")
        cam2world, features, jacobian, points = self.truth.evaluate(q)
        extra = {"q": q, "depths_m": points[:, 2], "intrinsics": self.truth.intrinsics.matrix, "sim_time": t}
        if self.geometry.target_moves:
            extra.update(self.geometry.target_truth(self.truth, q, t))
        if self.truth.fixed_camera is not None:  # the target moves with the tool
            extra["target2world"] = self.truth.target2world(q)
        return GroundTruth(cam2world=cam2world, features=features, jacobian=jacobian, extra=extra)

    def close(self) -> None:
        if self.closed:
            return
        self.physics_thread.stop()
        with self.lock:
            self.closed = True
