"""Options of the simulated world (the `world:` block of the stage that creates one: sapien_arm,
or sapien_mirror_camera) and the SAPIEN-free geometry derived from them."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Literal

import numpy as np
from pydantic import Field

from uvs_core.errors import ConfigError
from uvs_core.stages import StageConfig

from .chain import SerialChain, transform
from .marker_target import MarkerTargetConfig, marker_target
from .mount import FixedCamera, ToolPlate
from .projection import DotTarget, TruthModel
from .target_motion import IMAGE_VELOCITY_STEP_S, TargetMotion, moved_board_pose

BUILTIN_PREFIX = "builtin:"
PACKAGE_DIR = Path(__file__).resolve().parent.parent  # the built-in URDFs ship with the plugin


class WorldConfig(StageConfig):
    urdf: str = Field(default="builtin:ur5_like", description="robot URDF: 'builtin:<name>' for a file shipped in "
                      "uvs_plugins/sapien_sim, or a path to a URDF file (primitive or package-relative meshes)")
    camera_link: str = Field(default="camera_optical", description="link whose frame is the camera's OpenCV optical "
                                                                   "frame (z forward, x right, y down)")
    physics_rate_hz: float = Field(default=500.0, gt=0, le=20000, description="physics steps per simulated second")
    solver: Literal["pgs", "tgs"] = Field(default="pgs", description="PhysX solver; PGS tracks the drive reference "
                                          "~1000x closer than TGS here (measured: 5e-8 vs 1e-4 rad at 0.1 rad/s)")
    gravity_compensation: bool = Field(default=True, description="apply the passive (gravity + Coriolis) joint forces "
                                                                 "each step, as an industrial arm's controller does")
    drive_stiffness: float = Field(default=1.0e7, gt=0,
                                   description="PD drive stiffness toward the integrated reference, "
                                   "1/s^2 (acceleration-mode drive: the same bandwidth on every joint; PhysX drives "
                                   "are implicit, so gains above 1/dt^2 stay stable). 1e7: an abrupt stop from "
                                               "0.1 rad/s on all joints leaves <= 6e-5 rad transient error (1e4: 5e-3)")
    drive_damping: float = Field(default=6325.0, ge=0, description="PD drive damping on the velocity error, 1/s "
                                                                   "(2 sqrt(stiffness): critically damped)")
    robot_base_xyz: tuple[float, float, float] = Field(default=(0.0, 0.0, 0.4), description="robot base position in "
                                                       "world, m (it stands on a pedestal of this height)")
    robot_base_yaw_deg: float = Field(default=0.0, description="robot base rotation about world z, deg")
    board_center_xy: tuple[float, float] = Field(default=(-0.45, 0.0), description="centre of the target board on the "
                                                 "floor, world x y, m (in front of a UR5, which faces -x)")
    board_yaw_deg: float = Field(default=180.0, description="board rotation about world z, deg; the board's +x points "
                                                            "from dots 2-3 toward dots 1-4")
    board_size_m: float = Field(default=0.30, gt=0, description="side of the square dark board, m")
    board_thickness_m: float = Field(default=0.005, gt=0, description="board thickness, m (it lies on the floor)")
    dot_spacing_m: float = Field(default=0.10, gt=0, description="side of the square of dot centres, m")
    dot_radius_m: float = Field(default=0.011, gt=0, description="radius of dots 2-4, m")
    big_dot_scale: float = Field(default=1.5, gt=1, description="radius of dot 1 / radius of dots 2-4 (the label cue)")
    target_motion: TargetMotion | None = Field(default=None, description="how the board moves (geometry/"
                                               "target_motion.py): linear, circular, stop_and_go or random_walk; "
                                               "null: it stays put")
    target: Literal["dots", "marker"] = Field(default="dots", description="what the board shows: 'dots' (4 white "
                                              "dots, the paper's target) or 'marker' (one fiducial marker, `marker:`)")
    marker: MarkerTargetConfig = Field(default_factory=MarkerTargetConfig, description="with target: marker, the "
                                       "marker printed on the board (dictionary, id, size, margin)")
    camera_mount: Literal["hand", "fixed"] = Field(default="hand", description="'hand': the camera on the "
                                                  "camera_link, looking at the dots on the floor board (eye-in-hand); "
                                                  "'fixed': the camera on a stand at fixed_camera, watching the dots "
                                                  "on the plate the camera_link carries (eye-to-hand; no floor board)")
    fixed_camera: FixedCamera = Field(default_factory=FixedCamera, description="camera_mount 'fixed': the camera's "
                                      "pose on its stand")
    tool_plate: ToolPlate = Field(default_factory=ToolPlate, description="camera_mount 'fixed': the plate with the "
                                  "dots, carried by the camera_link")
    render_device: str = Field(default="auto", description="'auto' (CUDA GPU, else SAPIEN's 'cpu' Vulkan device) or "
                               "a sapien.Device alias such as 'cuda:0', 'cpu', 'pci:0000:01:00.0'")


def urdf_path(spec: str, key: str) -> Path:
    """Resolve the `urdf` option (at `key` in the pipeline file) to an existing file or raise
    ConfigError naming it."""
    if spec.startswith(BUILTIN_PREFIX):
        name = spec[len(BUILTIN_PREFIX):]
        path = PACKAGE_DIR / f"{name}.urdf"
        if not path.is_file():
            shipped = sorted(p.stem for p in PACKAGE_DIR.glob("*.urdf"))
            raise ConfigError.at(key, f"no built-in URDF {name!r}; shipped: {', '.join(shipped)}")
        return path
    path = Path(spec).expanduser()
    if not path.is_file():
        raise ConfigError.at(key, f"URDF file {str(path)!r} not found")
    return path


class WorldGeometry:
    """Everything about the world that needs no simulator: the float64 chain to the camera
    link, the robot base pose and the dot target. `options_key`: where the options are in the
    pipeline file, for error messages."""

    def __init__(self, config: WorldConfig, options_key: str = "arm.world"):
        self.config = config
        self.urdf_file = urdf_path(config.urdf, f"{options_key}.urdf")
        self.urdf_text = self.urdf_file.read_text()
        try:
            self.chain = SerialChain(self.urdf_text, config.camera_link)
        except ValueError as exc:
            raise ConfigError.at(options_key, f"{self.urdf_file}: {exc}") from None
        self.robot_base = transform(config.robot_base_xyz, (0, 0, math.radians(config.robot_base_yaw_deg)))
        board_top = (*config.board_center_xy, config.board_thickness_m)
        self.board_pose = transform(board_top, (0, 0, math.radians(config.board_yaw_deg)))
        self.fixed_camera = config.fixed_camera.pose() if config.camera_mount == "fixed" else None
        # the dots' frame: the board in world (hand), or the plate in the tool frame (fixed)
        self.plate_in_tool = config.tool_plate.pose_in_tool()
        dots_frame = self.board_pose if self.fixed_camera is None else self.plate_in_tool
        self.target = self._target_on(dots_frame)

    def _target_on(self, board_pose: np.ndarray) -> DotTarget:
        """The configured target (the dots, or the marker's corners) on a board at `board_pose`."""
        c = self.config
        if c.target == "marker":
            return marker_target(board_pose, c.marker)
        return DotTarget.square(board_pose, c.dot_spacing_m, c.dot_radius_m, c.big_dot_scale)

    @property
    def target_moves(self) -> bool:
        return self.config.target_motion is not None

    def target_at(self, t: float) -> DotTarget:
        """The dots at sim time t, s (the static target when the board does not move)."""
        motion = self.config.target_motion
        if motion is None:
            return self.target
        return self._target_on(moved_board_pose(self.board_pose, motion, t))

    def target_truth(self, truth: TruthModel, q: np.ndarray, t: float) -> dict:
        """For the ground truth of a moving board: its pose (4, 4) at t and the true image velocity
        of the target at fixed q, px/s (8,): central differences of the projections over
        +-IMAGE_VELOCITY_STEP_S."""
        h = IMAGE_VELOCITY_STEP_S
        after, before = (truth.features_of(q, self.target_at(t + s)) for s in (h, -h))
        return {"target_pose": self.target_at(t).board_pose, "target_image_velocity_px_s": (after - before) / (2 * h)}

    def truth_model(self, intrinsics=None) -> TruthModel:
        """The ground truth of this world seen by a camera with `intrinsics` (None: mounted later)."""
        return TruthModel(self.chain, self.robot_base, self.target, intrinsics, self.fixed_camera)

    def view_pose(self, distance_m: float, roll_deg: float = 0.0) -> np.ndarray:
        """Optical-frame pose (4, 4) on the board normal through the board centre, looking at it
        from distance_m, rolled roll_deg about the optical axis from the desired orientation
        (image x along board -y, image y along board -x)."""
        B = self.board_pose[:3, :3]
        R = np.column_stack([-B[:, 1], -B[:, 0], -B[:, 2]])
        c, s = math.cos(math.radians(roll_deg)), math.sin(math.radians(roll_deg))
        T = np.eye(4)
        T[:3, :3] = R @ np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])
        T[:3, 3] = self.board_pose[:3, 3] + distance_m * B[:, 2]
        return T
