"""The field's canonical servo tasks (benchmarks/suites/canonical.yaml), as start poses relative
to a goal view, for either camera mount.

Each task is the goal view's distance to the target and the camera's displacement from the goal
in the goal's optical frame (z forward, x right, y down); eye-to-hand realises the same
camera-to-target pose by moving the plate (scenario.start_tip_pose). Gans, Hutchinson & Corke
("Performance tests for visual servo control systems", IJRR 2003): rotation about the optical
axis (30, 90, 150, 180 deg), translation along it, rotation about the camera's y axis, a general
motion. ViSP's IBVS tutorial (tutorial-ibvs-4pts): start cMo = (0.15, -0.1, 1 m; theta-u 10, -10,
50 deg), goal cdMo = (0, 0, 0.75 m), a 0.2 m square; scaled by 0.5 to the board's 0.1 m square.
Corke's large-motion IBVS example (Robotics, Vision and Control: the camera at (1, 1, -3) m
turned 0.6 rad about z, 6 m from a 0.5 m square, goal 1 m in front of it) is too large for the
arm at the board's scale (the start 1.2 m from the target): it is scaled by 0.1 onto a 0.05 m
square of 5 mm dots (goal 0.1 m, start 0.6 m away), seen with fx = 400 px so that the goal square
fills about as much of the image as in Corke's example (his 1024 px image at fx = 800 px), with the
stand's camera brought 0.15 m nearer the arm for eye-to-hand.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .chain import axis_rotation
from .eye_to_hand import solve_relative_start
from .ik import solve_pose
from .mount import plate_facing_tool_pose
from .scenario import DESIRED_SEED
from .world_config import WorldConfig, WorldGeometry

X, Y, Z = np.eye(3)


def _pose(rotation: np.ndarray | None = None, translation=(0.0, 0.0, 0.0)) -> np.ndarray:
    T = np.eye(4) if rotation is None else np.array(rotation, float)
    T[:3, 3] = translation
    return T


def _theta_u(deg) -> np.ndarray:
    w = np.radians(deg)
    angle = float(np.linalg.norm(w))
    return axis_rotation(w / angle, angle)


def _visp_offset(scale: float) -> np.ndarray:
    c_m_o = _theta_u((10.0, -10.0, 50.0))
    c_m_o[:3, 3] = scale * np.array([0.15, -0.1, 1.0])
    return _pose(translation=(0, 0, scale * 0.75)) @ np.linalg.inv(c_m_o)  # c*Mc = c*Mo oMc


def _corke_offset(scale: float) -> np.ndarray:
    # goal camera 1 m in front of the square on its axis; start at (1, 1, -3) turned 0.6 rad about z,
    # the square at z = 3: in the goal camera's frame the start is 5 m farther back, 1 m across
    start = axis_rotation(Z, 0.6)
    start[:3, 3] = scale * np.array([1.0, 1.0, -5.0])
    return start


@dataclass(frozen=True)
class CanonicalTask:
    name: str
    goal_distance_m: float
    offset: np.ndarray  # (4, 4): the start camera in the goal optical frame
    roll_rad: float  # joint 6 is turned by this to seed the start's IK
    about: str
    world: dict = field(default_factory=dict)  # world options of the task's own target (both mounts)
    fixed_camera: dict | None = None  # eye-to-hand: the stand's camera for this task (None: the default)
    focal_px: float | None = None  # the camera's focal length for this task (None: the default)

    def world_config(self, mount: str) -> WorldConfig:
        """The world the task runs in, camera on the hand or on its stand."""
        camera = {"fixed_camera": self.fixed_camera} if mount == "fixed" and self.fixed_camera else {}
        return WorldConfig.model_validate({"camera_mount": mount, **self.world, **camera})

    def sets(self, mount: str) -> list[str]:
        """The suite's --set forms for the task's own world and camera (beyond camera_mount)."""
        out = [f"arm.world.{key}={value}" for key, value in self.world.items()]
        if mount == "fixed" and self.fixed_camera:
            out.append("arm.world.fixed_camera={" + ", ".join(f"{key}: {list(value)}" for key, value
                                                               in self.fixed_camera.items()) + "}")
        return out + ([f"camera.focal_px={self.focal_px}"] if self.focal_px is not None else [])


def canonical_tasks() -> list[CanonicalTask]:
    tasks = [CanonicalTask(f"rot_z_{deg}", 0.5, axis_rotation(Z, math.radians(deg)), math.radians(deg),
                           f"pure rotation of {deg} deg about the optical axis") for deg in (30, 90, 150, 180)]
    return tasks + [
        CanonicalTask("trans_z", 0.5, _pose(translation=(0, 0, -0.3)), 0.0,
                      "pure translation 0.3 m back along the optical axis (0.8 m from the target)"),
        CanonicalTask("rot_y", 0.5, axis_rotation(Y, math.radians(15)), 0.0,
                      "rotation of 15 deg about the camera's y axis, through the optical centre"),
        CanonicalTask("general", 0.5, _pose(axis_rotation(Z, math.radians(60)) @ axis_rotation(X, math.radians(10)),
                                            (0.03, -0.03, -0.2)), math.radians(60),
                      "60 deg about the optical axis, 10 deg about x, 0.2 m back and 0.04 m across"),
        CanonicalTask("visp_ibvs", 0.375, _visp_offset(0.5), math.radians(50),
                      "ViSP's IBVS tutorial start, scaled by 0.5 (goal 0.375 m)"),
        CanonicalTask("corke_large", 0.1, _corke_offset(0.1), 0.6,
                      "Corke's large-motion IBVS example, scaled by 0.1 (goal 0.1 m, start 0.6 m away, fx 400 px)",
                      world={"dot_spacing_m": 0.05, "dot_radius_m": 0.005},
                      fixed_camera={"position_m": (-0.35, -0.8, 0.75), "look_at_m": (-0.35, 0.15, 0.45)},
                      focal_px=400.0),
    ]


def goal_joints(geometry: WorldGeometry, distance_m: float, seed: np.ndarray) -> np.ndarray:
    """Joints (n,) of the goal view at distance_m: on the board's normal (hand) or the plate
    facing the fixed camera (fixed)."""
    if geometry.fixed_camera is None:
        tip = geometry.view_pose(distance_m)
    else:
        tip = plate_facing_tool_pose(geometry.fixed_camera, geometry.plate_in_tool, distance_m)
    q, converged = solve_pose(geometry.chain, geometry.robot_base, tip, seed)
    if not converged:
        raise RuntimeError(f"IK did not converge for the goal view at {distance_m} m")
    return q


def task_joints(geometry: WorldGeometry, task: CanonicalTask, seed: np.ndarray = DESIRED_SEED):
    """(goal, start) joints (n,) of `task` in `geometry`'s world."""
    desired = goal_joints(geometry, task.goal_distance_m, seed)
    return desired, solve_relative_start(geometry, desired, task.offset, task.roll_rad)
