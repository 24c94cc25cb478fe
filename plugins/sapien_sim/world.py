"""SimWorld: one SAPIEN scene with the arm, the dot target and (once a camera connects) the
eye-in-hand camera, shared by SapienArm and SapienCamera through the pipeline's resources.

Thread safety: every access to the scene holds `lock`, so a render never overlaps a physics step
(the physics thread steps it while the camera renders from another thread). Once rendering
is offloaded to a child process (render_process.py), a render holds the lock only to read q.
"""

from __future__ import annotations

import threading

import numpy as np

from uvs_core.errors import DeviceError
from uvs_core.records import GroundTruth

from . import scene_setup
from .eye_renderer import EyeRenderer
from .eye_to_hand_props import place_plate
from .geometry.camera_spec import CameraSpec, Intrinsics
from .geometry.world_config import WorldConfig, WorldGeometry
from .physics_thread import PhysicsThread
from .render_process import RenderProcess

MARKER_WINDOW_PX = 240  # one supersampled window over the marker: its print up to ~220 px across (0.10 m tag at 0.35 m)


class SimWorld:
    """The simulated arm, target and camera. Joint vectors are (n,) float64, rad and rad/s.
    `options_key`: where the world's options are in the pipeline file, for error messages."""

    def __init__(self, config: WorldConfig | None = None, options_key: str = "arm.world"):
        self.config = config if config is not None else WorldConfig()
        self.closed = False
        sapien = scene_setup.import_sapien()
        self._sapien = sapien
        self.geometry = WorldGeometry(self.config, options_key)
        self.lock = threading.RLock()
        self.scene, self.device = scene_setup.create_scene(sapien, self.config)
        self.robot = scene_setup.load_robot(sapien, self.scene, self.geometry)
        self.robot.set_sleep_threshold(0.0)  # a sleeping articulation ignores tiny velocity commands
        scene_setup.setup_drives(self.robot, self.config)
        props = scene_setup.add_props(sapien, self.scene, self.geometry)
        self._board = props.board  # moved by target_motion
        self._joints = self.robot.get_active_joints()
        self._camera_link = self.robot.find_link_by_name(self.config.camera_link)
        # eye-to-hand: the camera on its stand, the plate put at the tool before each render
        self._camera_mount = props.camera_mount if props.camera_mount is not None else self._camera_link.entity
        self._plate = props.plate
        self.dt = 1.0 / self.config.physics_rate_hz
        self.n = len(self._joints)
        self.lower, self.upper = self.geometry.chain.lower, self.geometry.chain.upper
        self.truth = self.geometry.truth_model()
        self._renderer: EyeRenderer | None = None
        self._render_process: RenderProcess | None = None
        self._steps = 0
        self._command = np.zeros(self.n)
        self._reference = self.joint_positions()
        self.physics_thread = PhysicsThread(self)

    # ----- state -------------------------------------------------------------------------------
    @property
    def sim_time(self) -> float:
        """Simulated seconds since the world was created (whole physics steps)."""
        return self._steps * self.dt

    @property
    def steps(self) -> int:
        """Physics steps taken since the world was created."""
        return self._steps

    @property
    def intrinsics(self) -> Intrinsics | None:
        """The camera's true intrinsics (for ground-truth scoring only); None before a camera mounts."""
        return self.truth.intrinsics

    def joint_positions(self) -> np.ndarray:
        """q (n,), rad, float64 of the articulation's float32 positions."""
        with self.lock:
            robot, _ = self._check_open()
            return robot.get_qpos().astype(np.float64)

    def joint_velocities(self) -> np.ndarray:
        """q_dot (n,), rad/s."""
        with self.lock:
            robot, _ = self._check_open()
            return robot.get_qvel().astype(np.float64)

    def set_command(self, u: np.ndarray) -> None:
        """Joint velocities (n,), rad/s, integrated from the next physics step on (already validated)."""
        with self.lock:
            self._command = np.array(u, dtype=np.float64)

    def place(self, q: np.ndarray) -> None:
        """Put the arm at q (n,), rad, at rest, with zero command and the reference reset to q."""
        q = np.asarray(q, dtype=np.float64)
        if q.shape != (self.n,) or not np.all(np.isfinite(q)):
            raise ValueError(f"place: expected {self.n} finite joint positions, got {q.tolist()}")
        if np.any(q < self.lower) or np.any(q > self.upper):
            raise ValueError(f"place: q={q.tolist()} outside the joint limits "
                             f"[{self.lower.tolist()}, {self.upper.tolist()}]")
        with self.lock:
            robot, _ = self._check_open()
            robot.set_qpos(q.astype(np.float32))
            robot.set_qvel(np.zeros(self.n, dtype=np.float32))
            self._command = np.zeros(self.n)
            self._reference = self.joint_positions()  # what the articulation holds, not the float64 ask
            self._apply_drive(np.zeros(self.n))

    def place_as_held(self, q32: np.ndarray) -> None:
        """Set the articulation's float32 positions exactly as another world's articulation holds
        them (the render process's kinematic copy; no velocity, drive or limit check)."""
        with self.lock:
            robot, _ = self._check_open()
            robot.set_qpos(q32)

    # ----- physics -----------------------------------------------------------------------------
    def step(self, count: int = 1) -> None:
        """Advance `count` physics steps, taking the lock per step (renders may interleave)."""
        for _ in range(count):
            with self.lock:
                self._physics_step(*self._check_open())

    def _physics_step(self, robot, scene) -> None:
        # The reference is integrated in float64: float32 joint positions cannot absorb
        # increments under half an ulp, which made small velocities stall.
        wanted = self._reference + self._command * self.dt
        self._reference = np.clip(wanted, self.lower, self.upper)
        feed_forward = np.where(self._reference == wanted, self._command, 0.0)  # stop at a limit
        self._apply_drive(feed_forward)
        if self.config.gravity_compensation:
            robot.set_qf(robot.compute_passive_force(True, True))
        scene.step()
        self._steps += 1
        if self.geometry.target_moves:
            self._move_board(self.sim_time)

    def _move_board(self, t: float) -> None:
        """Put the (kinematic) board where its trajectory has it at sim time t, for the renderer
        and the truth alike."""
        self.truth.target = self.geometry.target_at(t)
        assert self._board is not None, "a moving board is built kinematic (scene_setup.add_props)"
        self._board.set_pose(self._sapien.Pose(self.truth.target.board_pose.astype(np.float32)))

    def _apply_drive(self, velocity: np.ndarray) -> None:
        for joint, target, speed in zip(self._joints, self._reference, velocity, strict=True):
            joint.set_drive_target(float(target))
            joint.set_drive_velocity_target(float(speed))

    def _check_open(self):
        """The articulation and the scene, or DeviceError once the world is closed."""
        if self.closed or self.robot is None or self.scene is None:
            raise DeviceError("sapien_arm: the simulated world is closed")
        return self.robot, self.scene

    # ----- camera ------------------------------------------------------------------------------
    def mount_camera(self, camera: CameraSpec) -> None:
        """Mount the camera on the optical-frame link, or on its stand for camera_mount 'fixed'
        (one camera per world)."""
        with self.lock:
            if self._renderer is not None:
                raise DeviceError("sapien_camera: this world already has a camera; one camera per sapien_arm")
            union = MARKER_WINDOW_PX if self.config.target == "marker" else 0
            self._renderer = EyeRenderer(self._sapien, self.scene, self._camera_mount, camera, union)
            self.truth.intrinsics = camera.intrinsics

    @property
    def renderer(self) -> EyeRenderer | None:
        """This process's renderer of the mounted camera (None before one mounts)."""
        return self._renderer

    @property
    def rendering_offloaded(self) -> bool:
        return self._render_process is not None

    def offload_rendering(self) -> None:
        """Render in a child process from now on (see render_process.py); a no-op if already."""
        renderer = self._renderer
        if renderer is None:
            raise DeviceError("sapien_camera: no camera mounted in this world")
        if self.geometry.target_moves:
            raise DeviceError("sapien_camera: the render process renders a still copy of the world, and this "
                              "world's board moves (world.target_motion): set camera.render_process: never")
        if self._render_process is None:
            self._render_process = RenderProcess(self.config, renderer.camera)

    def render(self) -> tuple[np.ndarray, float]:
        """Render the current state: (grey image (H, W) uint8, sim time of capture, s)."""
        if self._renderer is None:
            raise DeviceError("sapien_camera: no camera mounted in this world")
        with self.lock:
            robot, _ = self._check_open()
            if self._render_process is None:
                if self._plate is not None:
                    place_plate(self._sapien, self._plate, self.geometry, robot.get_qpos().astype(np.float64))
                return self._renderer.render(), self.sim_time
            q, captured = robot.get_qpos(), self.sim_time
        return self._render_process.render(q), captured  # outside the lock: physics goes on meanwhile

    # ----- ground truth ------------------------------------------------------------------------
    def ground_truth(self) -> GroundTruth:
        """True optical-frame pose, projections and joint-image Jacobian at the current q.
        extra: q (n,), depths_m (4,) of the dot centres, intrinsics (3, 3), sim_time (and, for a
        moving board, target_pose (4, 4) and target_image_velocity_px_s (8,))."""
        with self.lock:
            q, t = self.joint_positions(), self.sim_time
        if self.truth.intrinsics is None:
            raise DeviceError("sapien_arm: ground truth needs the camera's intrinsics; connect a sapien_camera")
        cam2world, features, jacobian, points = self.truth.evaluate(q)
        extra = {"q": q, "depths_m": points[:, 2], "intrinsics": self.truth.intrinsics.matrix, "sim_time": t}
        if self.geometry.target_moves:
            extra.update(self.geometry.target_truth(self.truth, q, t))
        if self.truth.fixed_camera is not None:  # the target moves with the tool
            extra["target2world"] = self.truth.target2world(q)
        return GroundTruth(cam2world=cam2world, features=features, jacobian=jacobian, extra=extra)

    def link_pose(self) -> np.ndarray:
        """SAPIEN's (float32) pose (4, 4) of the camera link, for cross-checking the float64 chain."""
        with self.lock:
            return np.asarray(self._camera_link.entity_pose.to_transformation_matrix(), dtype=np.float64)

    def close(self) -> None:
        """Stop the physics thread and release the scene; safe to call twice."""
        if self.closed:
            return
        self.physics_thread.stop()
        if self._render_process is not None:
            self._render_process.close()
            self._render_process = None
        with self.lock:
            self.closed = True
            self._renderer = None
            self.scene = None
            self.robot = None
            self._joints = []
