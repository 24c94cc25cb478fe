"""Ground-truth scoring (simulation only): true feature error and camera pose error."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..records import GroundTruth

MOVING_TARGET_KEYS = ("target_pose", "target_image_velocity_px_s")


def pose_error(cam2world: np.ndarray, goal_cam2world: np.ndarray) -> tuple[float, float]:
    """Translation error in mm and rotation error in degrees of a camera pose against the goal's."""
    translation_mm = 1000.0 * float(np.linalg.norm(cam2world[:3, 3] - goal_cam2world[:3, 3]))
    relative = goal_cam2world[:3, :3].T @ cam2world[:3, :3]
    cos_angle = np.clip((np.trace(relative) - 1.0) / 2.0, -1.0, 1.0)
    return translation_mm, float(np.degrees(np.arccos(cos_angle)))


def truth_row(truth: GroundTruth, goal: GroundTruth | None) -> dict:
    """A step's ground truth. A world whose target moves (eye-to-hand: the dots on the tool) puts
    its pose in truth.extra["target2world"]; the row then has it, and the pose error is of the
    camera relative to the target, the pose the image depends on."""
    row: dict[str, Any] = {"cam2world": truth.cam2world, "f": truth.features, "J": truth.jacobian}
    for key in MOVING_TARGET_KEYS:  # a world whose target moves says where it is and how fast its image moves
        if key in truth.extra:
            row[key] = truth.extra[key]
    moving = "target2world" in truth.extra
    if moving:
        row["target2world"] = truth.extra["target2world"]
    if goal is not None:
        row["error_px"] = float(np.linalg.norm(goal.features - truth.features))
        if moving and "target2world" in goal.extra:
            pose, goal_pose = (np.linalg.solve(t.extra["target2world"], t.cam2world) for t in (truth, goal))
        else:
            pose, goal_pose = truth.cam2world, goal.cam2world
        row["translation_error_mm"], row["rotation_error_deg"] = pose_error(pose, goal_pose)
    return row
