"""Where the camera is: on the hand (eye-in-hand, the default: it looks at dots on a board on the
floor) or fixed on a stand (eye-to-hand: it watches the same four dots on a plate the tool carries).

The options are the world's (`camera_mount`, `fixed_camera`, `tool_plate` in world_config.py);
this module turns them into poses. The tool frame is the `camera_link` frame (the flange's
optical frame: z out of the tool). The plate lies across the tool's z, `offset_m` in front of
it, its dotted face looking along the tool's z; its frame is the tool's turned +90 deg about z,
chosen so that a fixed camera facing the plate with the same image x as the tool's sees the dots
in the eye-in-hand goal image's order (dot 1 top-left, 2 bottom-left, 3 bottom-right, 4 top-right).
"""

from __future__ import annotations

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

# The plate's frame in the tool frame, before its offset: columns tool y, -tool x, tool z.
PLATE_AXES_IN_TOOL = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
WORLD_UP = np.array([0.0, 0.0, 1.0])


class FixedCamera(BaseModel):
    """A camera on a stand: where it is and the point its optical axis goes through; its image's
    up is the world's up (image y along the world's -z as seen along the axis)."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)
    position_m: tuple[float, float, float] = Field(default=(-0.35, -0.95, 0.75), description="optical centre in "
                                                   "world, m (default: on a 0.75 m stand beside the arm, which faces "
                                                   "-x, looking across its workspace)")
    look_at_m: tuple[float, float, float] = Field(default=(-0.35, 0.0, 0.45), description="a point on the optical "
                                                  "axis, world, m; the axis must not be vertical (default: 17 deg "
                                                  "down toward the arm's base)")

    @model_validator(mode="after")
    def _not_vertical(self):
        axis = np.subtract(self.look_at_m, self.position_m)
        norm = float(np.linalg.norm(axis))
        if norm < 1e-6:
            raise ValueError("look_at_m must differ from position_m")
        if np.linalg.norm(np.cross(axis / norm, WORLD_UP)) < 0.1:
            raise ValueError(f"the optical axis {np.round(axis / norm, 3).tolist()} is within 6 deg of vertical: the "
                             "image's up (the world's up) is then undefined; tilt it")
        return self

    def pose(self) -> np.ndarray:
        """The optical frame's pose (4, 4) in world: z forward, x right, y down."""
        return look_at(np.asarray(self.position_m, float), np.asarray(self.look_at_m, float))


class ToolPlate(BaseModel):
    """The dark plate the tool carries in eye-to-hand, with the world's four dots on it
    (dot_spacing_m, dot_radius_m, big_dot_scale)."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)
    size_m: float = Field(default=0.16, gt=0, description="side of the square plate, m")
    thickness_m: float = Field(default=0.005, gt=0, description="plate thickness, m")
    offset_m: float = Field(default=0.02, ge=0, description="the plate's dotted face in front of the tool "
                                                            "frame, along its z, m")

    def pose_in_tool(self) -> np.ndarray:
        """The plate frame (origin at the dotted face's centre, z out of it) in the tool frame (4, 4)."""
        T = np.eye(4)
        T[:3, :3] = PLATE_AXES_IN_TOOL
        T[2, 3] = self.offset_m
        return T


def look_at(position: np.ndarray, target: np.ndarray) -> np.ndarray:
    """Optical-frame pose (4, 4) at `position` (3,) looking at `target` (3,), image up = world up."""
    z = (target - position) / np.linalg.norm(target - position)
    x = np.cross(z, -WORLD_UP)  # image right: y (down) is as close to -world z as the axis allows
    x /= np.linalg.norm(x)
    T = np.eye(4)
    T[:3, :3] = np.column_stack([x, np.cross(z, x), z])
    T[:3, 3] = position
    return T


def plate_facing_tool_pose(camera: np.ndarray, plate_in_tool: np.ndarray, distance_m: float) -> np.ndarray:
    """The tool pose (4, 4) that puts the plate's centre on the camera's (4, 4) optical axis,
    distance_m in front of it, its face toward the camera, with the tool's x along the image x
    (the eye-to-hand goal view)."""
    plate = np.eye(4)
    cx, cy, cz = camera[:3, 0], camera[:3, 1], camera[:3, 2]
    plate[:3, :3] = np.column_stack([-cy, -cx, -cz])  # as the eye-in-hand goal sees the board
    plate[:3, 3] = camera[:3, 3] + distance_m * cz
    return plate @ np.linalg.inv(plate_in_tool)
