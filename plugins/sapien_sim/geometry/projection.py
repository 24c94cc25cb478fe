"""Ground truth without SAPIEN: the dot target and the true projections and joint-image Jacobian
as functions of q (all float64).

Feature order: [u1, v1, ..., u4, v4]. Dot 1 is the large dot. In the board frame (x, y on the
board surface, z up out of it) the dot centres are 1: (+h, +h), 2: (-h, +h), 3: (-h, -h),
4: (+h, -h), h = half the square side. The desired view (scenario.py) looks down the board's -z
with image x along board -y and image y along board -x, so the image shows dot 1 top-left,
2 bottom-left, 3 bottom-right, 4 top-right: 1 -> 2 -> 3 -> 4 counter-clockwise on screen.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .camera_spec import Intrinsics
from .chain import SerialChain


@dataclass(frozen=True)
class DotTarget:
    """Four dots on a board. centers_world (4, 3) m, radii (4,) m, in feature order. With a
    fixed camera (eye-to-hand) the board is the tool's plate and "world" is the tool frame:
    centers_world and board_pose are then in the tool frame (TruthModel.dots_world gives them in
    world at q)."""

    centers_world: np.ndarray
    radii: np.ndarray
    board_pose: np.ndarray  # (4, 4): board frame (origin at the top-surface centre) in world

    @classmethod
    def square(cls, board_pose: np.ndarray, side: float, radius: float, big_scale: float) -> "DotTarget":
        h = side / 2
        local = np.array([[h, h, 0], [-h, h, 0], [-h, -h, 0], [h, -h, 0.0]])
        world = local @ board_pose[:3, :3].T + board_pose[:3, 3]
        return cls(world, np.array([radius * big_scale, radius, radius, radius]), np.array(board_pose, float))


def interaction_matrix(points_cam: np.ndarray, K: Intrinsics) -> np.ndarray:
    """Point interaction matrix in px, shape (2N, 6), for points (N, 3) in the optical frame:
    ds/dt = L [v; w] with the camera's velocity [v; w] expressed in its own frame."""
    rows = []
    for X, Y, Z in points_cam:
        x, y = X / Z, Y / Z
        rows.append([-K.fx / Z, 0, K.fx * x / Z, K.fx * x * y, -K.fx * (1 + x * x), K.fx * y])
        rows.append([0, -K.fy / Z, K.fy * y / Z, K.fy * (1 + y * y), -K.fy * x * y, -K.fy * x])
    return np.array(rows)


def point_motion_matrix(points_cam: np.ndarray, K: Intrinsics) -> np.ndarray:
    """Image motion of moving points seen by a still camera, shape (2N, 3N) in px per m: ds/dt =
    M dP/dt for points (N, 3) in the optical frame moving at dP/dt (N, 3), also in that frame."""
    M = np.zeros((2 * len(points_cam), 3 * len(points_cam)))
    for k, (X, Y, Z) in enumerate(points_cam):
        M[2 * k, 3 * k:3 * k + 3] = [K.fx / Z, 0, -K.fx * X / Z**2]
        M[2 * k + 1, 3 * k:3 * k + 3] = [0, K.fy / Z, -K.fy * Y / Z**2]
    return M


class TruthModel:
    """True camera pose, projections and Jacobian for joint positions q (n,), rad.
    `fixed_camera` (4, 4): the optical frame's pose in world for a camera on a stand (eye-to-hand;
    `target` is then the tool's plate, in the tool frame); None: the camera is the chain's tip."""

    def __init__(self, chain: SerialChain, robot_base: np.ndarray, target: DotTarget, intrinsics: Intrinsics | None,
                 fixed_camera: np.ndarray | None = None):
        self.chain, self.robot_base = chain, np.asarray(robot_base, float)
        self.target, self.intrinsics = target, intrinsics
        self.fixed_camera = None if fixed_camera is None else np.array(fixed_camera, float)

    def _need_intrinsics(self) -> Intrinsics:
        if self.intrinsics is None:
            raise RuntimeError("ground truth projections need the camera: connect a sapien_camera first")
        return self.intrinsics

    def cam2world(self, q: np.ndarray) -> np.ndarray:
        """Pose (4, 4) of the OpenCV optical frame in world."""
        if self.fixed_camera is not None:
            return self.fixed_camera.copy()
        return self.chain.tip_pose(q, self.robot_base)

    def target2world(self, q: np.ndarray) -> np.ndarray:
        """Pose (4, 4) of the dots' board (or the tool's plate) in world."""
        if self.fixed_camera is None:
            return self.target.board_pose.copy()
        return self.chain.tip_pose(q, self.robot_base) @ self.target.board_pose

    def points_in_camera(self, q: np.ndarray) -> np.ndarray:
        """Dot centres (4, 3) in the optical frame, m."""
        return self.evaluate_points(q)[1]

    def board_normal_in_camera(self, q: np.ndarray) -> np.ndarray:
        """The board's (or plate's) dotted-face normal (3,) in the optical frame."""
        R = self.cam2world(q)[:3, :3]
        return R.T @ self.target2world(q)[:3, 2]

    def evaluate_points(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(cam2world (4, 4), dot centres in the optical frame (4, 3) m)."""
        if self.fixed_camera is None:
            T = self.cam2world(q)
            return T, (self.target.centers_world - T[:3, 3]) @ T[:3, :3]
        T = self.fixed_camera
        return T.copy(), (self.dots_world(q) - T[:3, 3]) @ T[:3, :3]

    def dots_world(self, q: np.ndarray) -> np.ndarray:
        """Dot centres (4, 3) in world, m."""
        if self.fixed_camera is None:
            return self.target.centers_world.copy()
        tool = self.chain.tip_pose(q, self.robot_base)
        return self.target.centers_world @ tool[:3, :3].T + tool[:3, 3]

    def features(self, q: np.ndarray) -> np.ndarray:
        """True projections (8,) px, [u1, v1, ..., u4, v4]; NaN for a dot behind the camera."""
        return self.evaluate(q)[1]

    def features_of(self, q: np.ndarray, target: DotTarget) -> np.ndarray:
        """The projections (8,) px of another target's dots (a moved board) at joint positions q."""
        K = self._need_intrinsics()
        T = self.cam2world(q)
        P = (target.centers_world - T[:3, 3]) @ T[:3, :3]
        return np.column_stack([K.fx * P[:, 0] / P[:, 2] + K.cx, K.fy * P[:, 1] / P[:, 2] + K.cy]).reshape(-1)

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """True joint-image Jacobian (8, n), px/rad: L(s, Z) times the optical frame's body Jacobian
        (hand), or the image motion of the plate's dots moved by the tool (fixed)."""
        return self.evaluate(q)[2]

    def evaluate(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(cam2world (4, 4), features (8,) px, jacobian (8, n) px/rad, points in camera (4, 3) m)
        from one forward-kinematics pass."""
        K = self._need_intrinsics()
        if self.fixed_camera is not None:
            return self._evaluate_fixed(q, K)
        T, J_body = self.chain.pose_and_body_jacobian(q, self.robot_base)
        P = (self.target.centers_world - T[:3, 3]) @ T[:3, :3]
        return T, self._project(P, K), interaction_matrix(P, K) @ J_body, P

    def _evaluate_fixed(self, q: np.ndarray, K: Intrinsics):
        tool, J_body = self.chain.pose_and_body_jacobian(q, self.robot_base)
        camera = self.fixed_camera
        assert camera is not None
        local = self.target.centers_world  # the dots in the tool frame
        P = (local @ tool[:3, :3].T + tool[:3, 3] - camera[:3, 3]) @ camera[:3, :3]
        # a dot's velocity in the tool frame: v + w x p = [I, -skew(p)] [v; w]; then into the camera frame
        to_camera = camera[:3, :3].T @ tool[:3, :3]
        velocity = np.vstack([to_camera @ np.hstack([np.eye(3), -_skew(p)]) @ J_body for p in local])  # (12, n)
        return camera.copy(), self._project(P, K), point_motion_matrix(P, K) @ velocity, P

    @staticmethod
    def _project(P: np.ndarray, K: Intrinsics) -> np.ndarray:
        with np.errstate(divide="ignore", invalid="ignore"):
            uv = np.column_stack([K.fx * P[:, 0] / P[:, 2] + K.cx, K.fy * P[:, 1] / P[:, 2] + K.cy])
        uv[P[:, 2] <= 0] = np.nan
        return uv.reshape(-1)

    def dot_radii_px(self, q: np.ndarray) -> np.ndarray:
        """Approximate imaged dot radii (4,) px: f * r / Z at each dot's depth."""
        K = self._need_intrinsics()
        return math.sqrt(K.fx * K.fy) * self.target.radii / self.points_in_camera(q)[:, 2]

    def inside_image(self, q: np.ndarray, margin_px: float) -> bool:
        """True when every dot (centre and rim) is in front of the camera and at least
        margin_px inside the image border."""
        K = self._need_intrinsics()
        uv = self.features(q).reshape(-1, 2)
        if not np.all(np.isfinite(uv)):
            return False
        reach = margin_px + self.dot_radii_px(q)
        return bool(np.all(uv[:, 0] >= reach) and np.all(uv[:, 0] <= K.width - reach)
                    and np.all(uv[:, 1] >= reach) and np.all(uv[:, 1] <= K.height - reach))


def _skew(p: np.ndarray) -> np.ndarray:
    return np.array([[0, -p[2], p[1]], [p[2], 0, -p[0]], [-p[1], p[0], 0]])
