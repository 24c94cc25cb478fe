"""The SAPIEN props of `camera_mount: fixed` (eye-to-hand): the camera's stand, the entity the
camera is mounted on, and the plate the tool carries (with the dots or the marker).

The plate is a kinematic, visual-only actor put at the tool's pose before each render. Its pose
comes from the float64 chain at the articulation's (float32) joint positions, the same numbers
ground truth uses, so the rendered plate and the true projections agree; a visual fixed to the
URDF's tool link would also change the arm's masses and so its gravity compensation.

Every function takes the imported `sapien` module, so importing this file needs no SAPIEN.
"""

from __future__ import annotations

import numpy as np

from .geometry.world_config import WorldGeometry

STAND = (0.3, 0.3, 0.32)
STAND_HALF_SIDE_M = 0.03
BODY_BEHIND_M = 0.06  # the camera body's box reaches this far behind the optical centre


def add_fixed_camera_props(sapien, scene, geometry: WorldGeometry, plate_colour, add_target):
    """Add the stand and the plate, its target drawn by add_target(builder, Pose, geometry, face)
    (scene_setup.add_target); returns (camera mount entity, plate actor)."""
    camera = geometry.fixed_camera
    assert camera is not None, "only for camera_mount: fixed"
    x, y, z = camera[:3, 3]
    body = camera[:3, 3] - BODY_BEHIND_M * camera[:3, 2]  # the stand's post ends below the camera body

    def stand(builder):
        h = max(body[2], 0.01) / 2
        builder.add_box_visual(sapien.Pose([body[0], body[1], h]), [STAND_HALF_SIDE_M / 2] * 2 + [h], STAND)

    builder = scene.create_actor_builder()
    stand(builder)
    builder.build_static(name="camera_stand")
    mount = sapien.Entity()
    mount.name = "fixed_camera"
    mount.set_pose(sapien.Pose(camera.astype(np.float32)))
    scene.add_entity(mount)
    plate = _plate_builder(sapien, scene, geometry, plate_colour, add_target)
    return mount, plate


def _plate_builder(sapien, scene, geometry: WorldGeometry, plate_colour, add_target):
    """The plate (frame: its target face's centre, z out of it) with the target, as a kinematic actor."""
    options = geometry.config.tool_plate
    half, Pose = options.size_m / 2, sapien.Pose
    builder = scene.create_actor_builder()
    builder.add_box_visual(Pose([0, 0, -options.thickness_m / 2]), [half, half, options.thickness_m / 2],
                           plate_colour)
    add_target(builder, Pose, geometry, geometry.plate_in_tool)  # the dots' centres are given in the tool frame
    return builder.build_kinematic(name="tool_plate")


def place_plate(sapien, plate, geometry: WorldGeometry, q: np.ndarray) -> None:
    """Put the plate where the tool at joint positions q (n,) carries it."""
    pose = geometry.chain.tip_pose(q, geometry.robot_base) @ geometry.plate_in_tool
    plate.set_pose(sapien.Pose(pose.astype(np.float32)))
