"""The eye-to-hand scenario: the paper's task seen from a camera on a stand.

World: `camera_mount: fixed` with the default fixed_camera (at (-0.35, -0.95, 0.75) m beside
the arm, looking along world +y and 17 deg down, image up = world up) and tool_plate (0.16 m,
dots as on the floor board). Desired: the
plate's centre on the optical axis 0.5 m from the camera, facing it, so the goal image is the
eye-in-hand one (a 120 px square, dot 1 top-left). Start: the paper's relative motion, the
camera-to-plate pose rolled +90 deg about the optical axis and 0.3 m farther (0.8 m): the
tool carries the plate there. Both on the elbow-up branch of DESIRED_SEED (elbow ~1.7 rad, wrist 2 at
-0.64 rad: the true Jacobian's condition number 234 at the goal, the eye-in-hand goal's 677).

The constants are `derive_eye_to_hand_joints()` rounded to 6 decimals (rerun after changing the
URDF or the layout); examples/eye_to_hand.yaml uses them.
"""

from __future__ import annotations

import math

import numpy as np

from .ik import solve_pose
from .mount import plate_facing_tool_pose
from .scenario import DESIRED_DISTANCE_M, START_DISTANCE_M, START_ROLL_DEG, start_tip_pose
from .world_config import WorldConfig, WorldGeometry

DESIRED_SEED = np.array([0.57, -0.7, 1.7, 1.6, -0.64, 0.44])
EYE_TO_HAND_WORLD = WorldConfig(camera_mount="fixed")

EYE_TO_HAND_DESIRED_JOINTS = np.array([0.573193, -0.703977, 1.70772, 1.61055, -0.64154, 0.436508])
EYE_TO_HAND_START_JOINTS = np.array([-0.177405, -1.08563, 2.194782, -0.047962, -0.3522, 3.678614])


def relative_view(distance_m: float, roll_deg: float, desired_distance_m: float = DESIRED_DISTANCE_M) -> np.ndarray:
    """The camera's displacement (4, 4) in the goal view's optical frame: rolled roll_deg about
    the optical axis and (distance_m - desired_distance_m) farther back along it."""
    c, s = math.cos(math.radians(roll_deg)), math.sin(math.radians(roll_deg))
    offset = np.eye(4)
    offset[:3, :3] = [[c, -s, 0], [s, c, 0], [0, 0, 1.0]]
    offset[2, 3] = desired_distance_m - distance_m
    return offset


def solve_relative_start(geometry: WorldGeometry, desired: np.ndarray, offset: np.ndarray, roll_rad: float,
                         seed: np.ndarray | None = None) -> np.ndarray:
    """Joints (n,) of the start whose camera-to-target pose is the goal's moved by `offset`
    (4, 4, in the goal's optical frame), either mount; IK seeded from `desired` with joint 6
    turned by roll_rad unless `seed` is given. RuntimeError when IK does not converge."""
    truth = geometry.truth_model()
    start_seed = np.array(desired, float) if seed is None else np.asarray(seed, float)
    if seed is None:
        start_seed[-1] += roll_rad
    tip = start_tip_pose(truth, desired, truth.cam2world(desired) @ offset)
    q, converged = solve_pose(geometry.chain, geometry.robot_base, tip, start_seed)
    if not converged:
        raise RuntimeError(f"IK did not converge for the tip pose\n{tip}")
    return q


def derive_eye_to_hand_joints(geometry: WorldGeometry | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(desired, start) joints (6,), rad, of the eye-to-hand scenario, full float64 precision."""
    geometry = geometry if geometry is not None else WorldGeometry(EYE_TO_HAND_WORLD)
    assert geometry.fixed_camera is not None, "the eye-to-hand scenario needs camera_mount: fixed"
    tool = plate_facing_tool_pose(geometry.fixed_camera, geometry.plate_in_tool, DESIRED_DISTANCE_M)
    desired, converged = solve_pose(geometry.chain, geometry.robot_base, tool, DESIRED_SEED)
    if not converged:
        raise RuntimeError(f"IK did not converge for the eye-to-hand goal tool pose\n{tool}")
    offset = relative_view(START_DISTANCE_M, START_ROLL_DEG)
    return desired, solve_relative_start(geometry, desired, offset, math.radians(START_ROLL_DEG))
