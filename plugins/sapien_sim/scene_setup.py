"""Building the SAPIEN scene: device, scene, robot, static props, mounted camera.

Every function takes the imported `sapien` module, so importing this file needs no SAPIEN.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import cv2
import numpy as np

from uvs_core.errors import DependencyNotInstalled, DeviceError

from .geometry.camera_spec import CameraSpec, Intrinsics
from .geometry.marker_target import LAYER_HALF_THICKNESS_M, marker_patches
from .geometry.world_config import WorldConfig, WorldGeometry

# SAPIEN's camera entity looks along its x with y left and z up; this rotation (columns: camera
# x, y, z in the optical frame) mounts it so the optical frame is z forward, x right, y down.
OPTICAL_TO_SAPIEN_CAMERA = np.array([[0, -1, 0], [0, 0, -1], [1, 0, 0]], dtype=float)
# Cylinders in SAPIEN lie along x; this quaternion (w, x, y, z: -90 deg about y) stands them on z.
X_TO_Z = [np.sqrt(0.5), 0.0, -np.sqrt(0.5), 0.0]
# Grey levels under the trivial shader: everything but the dots stays far below white.
FLOOR, PEDESTAL, BOARD, DOT = (0.2, 0.2, 0.2), (0.3, 0.3, 0.32), (0.1, 0.1, 0.1), (1.0, 1.0, 1.0)
MARKER_BLACK = (0.05, 0.05, 0.05)
DOT_HALF_THICKNESS = 0.05e-3  # 0.1 mm discs: thick ones show side walls off axis and bias centroids


def import_sapien():
    """The sapien module, or DependencyNotInstalled saying how to install it."""
    try:
        import sapien
    except ImportError as exc:
        raise DependencyNotInstalled(
            f"the sapien_sim plugin needs SAPIEN 3.0.3 ({exc}): run scripts/install.sh, or "
            "`pip install 'uvs-servo[sim]'` plus `pip install --no-deps sapien==3.0.3` "
            "(in the uvs checkout: `pip install -e '.[sim]'`)") from None
    return sapien


def pick_render_device(sapien, alias: str):
    """A Vulkan device that can render: for 'auto' a CUDA GPU, else SAPIEN's 'cpu' device
    (Mesa lavapipe), else the first PCI device."""
    tried = []
    for candidate in (["cuda", "cpu", "pci:0"] if alias == "auto" else [alias]):
        try:
            device = sapien.Device(candidate)
        except RuntimeError as exc:
            tried.append(f"{candidate!r}: {exc}")
            continue
        if device.can_render():
            return device
        tried.append(f"{candidate!r}: cannot render")
    raise DeviceError(
        "sapien_arm: no Vulkan device can render (" + "; ".join(tried) + "). Without a GPU, install "
        "mesa-vulkan-drivers >= 24.3 (Debian bookworm: from bookworm-backports), i.e. run "
        "scripts/install-system.sh; with a GPU, install its Vulkan driver")


def create_scene(sapien, config: WorldConfig):
    """An empty scene with the trivial camera shader and the configured solver and rate."""
    device = pick_render_device(sapien, config.render_device)
    # Both are process-global and only take effect for scenes created afterwards.
    sapien.render.set_camera_shader_dir("trivial")  # base colour only: ~8 ms instead of ~300 ms
    # 8-bit colour instead of float32 RGBA: ~25% faster pictures and 4x less to read back; the
    # trivial shader's samples are flat material colours, so nothing is lost before the box filter.
    sapien.render.set_picture_format("Color", "r8g8b8a8unorm")
    sapien.physx.set_scene_config(enable_tgs=(config.solver == "tgs"))
    try:
        scene = sapien.Scene([sapien.physx.PhysxCpuSystem(), sapien.render.RenderSystem(device)])
    except RuntimeError as exc:
        raise DeviceError(f"sapien_arm: cannot create a SAPIEN scene on {device}: {exc}") from None
    scene.set_timestep(1.0 / config.physics_rate_hz)
    return scene, device


def load_robot(sapien, scene, geometry: WorldGeometry):
    """The fixed-base articulation placed at the configured base pose."""
    loader = scene.create_urdf_loader()
    loader.fix_root_link = True
    try:
        robot = loader.load(str(geometry.urdf_file))
    except Exception as exc:  # the loader raises bare Exceptions and asserts
        raise DeviceError(f"sapien_arm: cannot load URDF {geometry.urdf_file}: {exc}") from None
    robot.set_root_pose(sapien.Pose(geometry.robot_base.astype(np.float32)))
    names = [j.name for j in robot.get_active_joints()]
    if names != geometry.chain.names:
        raise DeviceError(f"sapien_arm: {geometry.urdf_file}: active joints {names} are not the chain to "
                          f"{geometry.chain.tip_link!r} ({geometry.chain.names}); only serial arms are supported")
    return robot


def setup_drives(robot, config: WorldConfig) -> None:
    """Zero friction (PhysX adds 0.05 after URDF loading) and PD position+velocity drives."""
    for joint in robot.get_active_joints():
        joint.set_friction(0.0)
        joint.set_drive_properties(config.drive_stiffness, config.drive_damping, mode="acceleration")


class Props(NamedTuple):
    """What the world moves or mounts on after the scene is built (None where it has none)."""

    board: Any = None  # the board's actor: kinematic when world.target_motion moves it
    camera_mount: Any = None  # camera_mount 'fixed': the stand's entity the camera is mounted on
    plate: Any = None  # camera_mount 'fixed': the tool's plate actor, placed before each render


def add_props(sapien, scene, geometry: WorldGeometry) -> Props:
    """Visual-only floor, pedestal, and the dark board with white dots (or a marker), or, for a
    fixed camera, its stand and the tool's plate (eye_to_hand_props.py); nothing collides."""
    cfg, Pose = geometry.config, sapien.Pose

    def static(name, add):
        builder = scene.create_actor_builder()
        add(builder)
        builder.build_static(name=name)

    static("floor", lambda b: b.add_box_visual(Pose([0, 0, -0.01]), [3, 3, 0.01], FLOOR))
    x, y, z = cfg.robot_base_xyz
    static("pedestal", lambda b: b.add_box_visual(Pose([x, y, z / 2]), [0.1, 0.1, z / 2], PEDESTAL))
    if geometry.fixed_camera is not None:
        from .eye_to_hand_props import add_fixed_camera_props
        mount, plate = add_fixed_camera_props(sapien, scene, geometry, BOARD, add_target)
        return Props(camera_mount=mount, plate=plate)
    half = cfg.board_size_m / 2
    board_pose = Pose(geometry.board_pose.astype(np.float32))

    def board(builder):
        builder.add_box_visual(Pose([0, 0, -cfg.board_thickness_m / 2]), [half, half, cfg.board_thickness_m / 2], BOARD)
        add_target(builder, Pose, geometry, geometry.board_pose)
        builder.set_initial_pose(board_pose)

    builder = scene.create_actor_builder()
    board(builder)
    if geometry.target_moves:
        return Props(board=builder.build_kinematic(name="target_board"))
    return Props(board=builder.build_static(name="target_board"))


def add_target(builder, Pose, geometry: WorldGeometry, face: np.ndarray) -> None:
    """The target's visuals on the face of a board or plate, in the face's own frame: the marker's
    print, or the dots. geometry.target gives the dots' centres in the frame that `face` (4, 4) is
    a pose in: the world for the board, the tool for the plate."""
    if geometry.config.target == "marker":
        add_marker(builder, Pose, geometry.config.marker)
        return
    for center, radius in zip(geometry.target.centers_world, geometry.target.radii, strict=True):
        local = face[:3, :3].T @ (center - face[:3, 3])
        builder.add_cylinder_visual(Pose([local[0], local[1], DOT_HALF_THICKNESS], X_TO_Z), float(radius),
                                    DOT_HALF_THICKNESS, DOT)


def add_marker(builder, Pose, marker) -> None:
    """The printed marker as flat boxes in layers (margin, black square, white cells): exact edges under the
    trivial shader, where a texture on SAPIEN's box or plane primitives covers only part of a face."""
    half_turn = np.radians(marker.yaw_deg) / 2
    turn = [float(np.cos(half_turn)), 0.0, 0.0, float(np.sin(half_turn))]  # about the board normal
    for patch in marker_patches(marker):
        z = patch.top_m - LAYER_HALF_THICKNESS_M
        builder.add_box_visual(Pose([*patch.centre, z], turn), [*patch.half, LAYER_HALF_THICKNESS_M],
                               DOT if patch.white else MARKER_BLACK)


def mount_camera(sapien, scene, link_entity, camera: CameraSpec):
    """A camera rendering supersample x the image size, mounted on the optical-frame link (or
    the fixed camera's mount entity)."""
    pose = np.eye(4)
    pose[:3, :3] = OPTICAL_TO_SAPIEN_CAMERA
    size, k = camera.intrinsics, camera.supersample
    return scene.add_mounted_camera("eye_in_hand", link_entity, sapien.Pose(pose.astype(np.float32)),
                                    size.width * k, size.height * k, size.fovy_rad, camera.near_m, camera.far_m)


def picture_to_grey(rgba: np.ndarray, supersample: int, intrinsics: Intrinsics) -> np.ndarray:
    """A camera's Color picture (kH, kW, 4) as the grey (H, W) uint8 image: 0.299 R + 0.587 G +
    0.114 B, then a k x k box filter (each output pixel averages its samples: anti-aliasing)."""
    if rgba.dtype != np.uint8:  # float RGBA in [0, 1] if the 8-bit picture format did not apply
        rgba = np.clip(np.rint(rgba * 255.0), 0, 255).astype(np.uint8)
    grey = cv2.cvtColor(rgba, cv2.COLOR_RGBA2GRAY)
    if supersample > 1:
        mean = cv2.resize(grey.astype(np.float32), (intrinsics.width, intrinsics.height), interpolation=cv2.INTER_AREA)
        grey = np.clip(np.rint(mean), 0, 255).astype(np.uint8)
    return grey
