"""A run directory's records as ROS 2 messages, oldest first. Stamps (header and bag time) are the
pipeline clock as ROS time (simulated seconds in lockstep; steps at the row's `t`, images at
their capture time).

| topic | type | from |
|---|---|---|
| /uvs/joint_states | sensor_msgs/msg/JointState | q (position), q_dot (velocity), joints named joint_1..n |
| /uvs/joint_velocity_command | std_msgs/msg/Float64MultiArray | u as sent, rad/s (what ros2_control's |
|                             |                                | velocity forward-command controller takes) |
| /uvs/features | std_msgs/msg/Float64MultiArray | f, px, dims points x uv (NaN where a point is lost) |
| /uvs/features_goal | std_msgs/msg/Float64MultiArray | f*, once, at the first step |
| /uvs/error_px | std_msgs/msg/Float64 | error_px |
| /uvs/cond_j_hat | std_msgs/msg/Float64 | cond_J_hat |
| /uvs/truth/error_px | std_msgs/msg/Float64 | simulation: truth.error_px |
| /uvs/truth/camera_pose | geometry_msgs/msg/PoseStamped | simulation: truth.cam2world (frame "world", optical frame) |
| /uvs/camera/image_raw | sensor_msgs/msg/Image | camera.avi frames (bgr8), when record.video was on |
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..runtime.recorder import read_steps
from ..runtime.video import read_video

TOPICS = {
    "/uvs/joint_states": "sensor_msgs/msg/JointState",
    "/uvs/joint_velocity_command": "std_msgs/msg/Float64MultiArray",
    "/uvs/features": "std_msgs/msg/Float64MultiArray",
    "/uvs/features_goal": "std_msgs/msg/Float64MultiArray",
    "/uvs/error_px": "std_msgs/msg/Float64",
    "/uvs/cond_j_hat": "std_msgs/msg/Float64",
    "/uvs/truth/error_px": "std_msgs/msg/Float64",
    "/uvs/truth/camera_pose": "geometry_msgs/msg/PoseStamped",
    "/uvs/camera/image_raw": "sensor_msgs/msg/Image",
}
CAMERA_FRAME, WORLD_FRAME = "camera_optical", "world"


@dataclass(frozen=True)
class Message:
    topic: str
    time_ns: int
    message: Any  # a rosbags type-store message of TOPICS[topic]


def nanoseconds(t: float) -> int:
    return round(t * 1e9)


def _vector(values: list | None) -> np.ndarray:
    return np.array([math.nan if v is None else v for v in values or []], dtype=np.float64)


def quaternion(rotation: np.ndarray) -> tuple[float, float, float, float]:
    """(x, y, z, w) of a rotation matrix (3, 3), w >= 0. Shepperd's method: from the largest of
    the four squared components, so rotations near 180 deg (a camera looking down) stay exact."""
    m = rotation
    trace = m[0, 0] + m[1, 1] + m[2, 2]
    squares = [1 + 2 * m[0, 0] - trace, 1 + 2 * m[1, 1] - trace, 1 + 2 * m[2, 2] - trace, 1 + trace]  # 4 x^2 ...
    k = int(np.argmax(squares))
    s = 2 * math.sqrt(squares[k])
    if k == 0:
        q = (s / 4, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s, (m[2, 1] - m[1, 2]) / s)
    elif k == 1:
        q = ((m[0, 1] + m[1, 0]) / s, s / 4, (m[1, 2] + m[2, 1]) / s, (m[0, 2] - m[2, 0]) / s)
    elif k == 2:
        q = ((m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, s / 4, (m[1, 0] - m[0, 1]) / s)
    else:
        q = ((m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s, s / 4)
    sign = -1.0 if q[3] < 0 else 1.0
    return sign * q[0], sign * q[1], sign * q[2], sign * q[3]


class MessageBuilder:
    """Builds the messages of TOPICS from record rows and frames with one type store."""

    def __init__(self, typestore: Any):
        self.types = typestore.types

    def _header(self, time_ns: int, frame_id: str = "") -> Any:
        sec, nanosec = divmod(time_ns, 1_000_000_000)
        stamp = self.types["builtin_interfaces/msg/Time"](sec=sec, nanosec=nanosec)
        return self.types["std_msgs/msg/Header"](stamp=stamp, frame_id=frame_id)

    def _array(self, values: np.ndarray, *dims: tuple[str, int]) -> Any:
        dim_type = self.types["std_msgs/msg/MultiArrayDimension"]
        strides = [math.prod(size for _, size in dims[i:]) for i in range(len(dims))]
        layout = self.types["std_msgs/msg/MultiArrayLayout"](
            dim=[dim_type(label=label, size=size, stride=stride)
                 for (label, size), stride in zip(dims, strides, strict=True)],
            data_offset=0)
        return self.types["std_msgs/msg/Float64MultiArray"](layout=layout, data=values)

    def _float(self, value: float | None) -> Any:
        return self.types["std_msgs/msg/Float64"](data=math.nan if value is None else float(value))

    def row(self, row: dict, first: bool) -> Iterator[Message]:
        t = nanoseconds(row["t"])
        q, q_dot, u, f = _vector(row["q"]), _vector(row["q_dot"]), _vector(row["u"]), _vector(row["f"])
        yield Message("/uvs/joint_states", t, self.types["sensor_msgs/msg/JointState"](
            header=self._header(t), name=[f"joint_{i + 1}" for i in range(q.size)], position=q, velocity=q_dot,
            effort=np.zeros(0)))
        yield Message("/uvs/joint_velocity_command", t, self._array(u, ("joints", u.size)))
        yield Message("/uvs/features", t, self._array(f, ("points", f.size // 2), ("uv", 2)))
        if first:
            f_star = _vector(row["f_star"])
            yield Message("/uvs/features_goal", t, self._array(f_star, ("points", f_star.size // 2), ("uv", 2)))
        yield Message("/uvs/error_px", t, self._float(row.get("error_px")))
        yield Message("/uvs/cond_j_hat", t, self._float(row.get("cond_J_hat")))
        truth = row.get("truth")
        if truth:
            yield Message("/uvs/truth/error_px", t, self._float(truth.get("error_px")))
            yield Message("/uvs/truth/camera_pose", t, self._pose(t, np.asarray(truth["cam2world"], dtype=float)))

    def _pose(self, time_ns: int, cam2world: np.ndarray) -> Any:
        types = self.types
        x, y, z, w = quaternion(cam2world[:3, :3])
        position = types["geometry_msgs/msg/Point"](x=cam2world[0, 3], y=cam2world[1, 3], z=cam2world[2, 3])
        orientation = types["geometry_msgs/msg/Quaternion"](x=x, y=y, z=z, w=w)
        return types["geometry_msgs/msg/PoseStamped"](
            header=self._header(time_ns, WORLD_FRAME),
            pose=types["geometry_msgs/msg/Pose"](position=position, orientation=orientation))

    def image(self, time_ns: int, image: np.ndarray) -> Message:
        height, width = image.shape[:2]
        channels = 1 if image.ndim == 2 else image.shape[2]
        return Message("/uvs/camera/image_raw", time_ns, self.types["sensor_msgs/msg/Image"](
            header=self._header(time_ns, CAMERA_FRAME), height=height, width=width,
            encoding="mono8" if channels == 1 else "bgr8", is_bigendian=0, step=width * channels,
            data=np.ascontiguousarray(image, dtype=np.uint8).reshape(-1)))


@dataclass
class ExportCounts:
    rows: int = 0
    frames: int = 0
    frames_without_time: int = 0  # camera.avi frames camera.jsonl has no capture time for: not exported


def run_messages(run_dir: Path, builder: MessageBuilder, counts: ExportCounts) -> Iterator[Message]:
    """Every message of the run, in time order (steps and frames merged)."""
    def from_rows() -> Iterator[Message]:
        for index, row in enumerate(read_steps(run_dir)):
            counts.rows += 1
            yield from builder.row(row, first=index == 0)

    def from_frames() -> Iterator[Message]:
        for _, t, image in read_video(run_dir):
            if t is None:
                counts.frames_without_time += 1
                continue
            counts.frames += 1
            yield builder.image(nanoseconds(t), image)

    return heapq.merge(from_rows(), from_frames(), key=lambda message: message.time_ns)
