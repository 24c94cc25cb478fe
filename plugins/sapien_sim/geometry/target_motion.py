"""How the target board moves: the `target_motion:` option of a simulated world (SAPIEN-free).

The board slides on the floor and turns about its normal; each trajectory gives its offset from
the board's configured pose as a function of sim time t, s (the board holds still before
`start_s`, so the goal image and the exploratory moves can be taken of a still target):

    linear        p(tau) = v tau,                   yaw(tau) = w tau
    circular      p(tau) = r (cos(2 pi tau / T) - 1, sin(2 pi tau / T)),   speed 2 pi r / T
    stop_and_go   moves at v for move_s, holds for stop_s, again and again
    random_walk   a smooth seeded path: its velocity a sum of sinusoids (frequencies drawn around
                  1 / correlation_s, random phases), scaled to an RMS speed speed_m_s; bounded

with tau = max(0, t - start_s), p in world x y, m, yaw in rad. Every trajectory is a pure
function of t, so the truth (pose, image velocity by central differences) needs no stepping.
"""

from __future__ import annotations

import math
from typing import Annotated, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from .chain import transform

RANDOM_WALK_TERMS = 8  # sinusoids per axis: enough that the path shows no single period


class _Motion(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)
    start_s: float = Field(default=0.0, ge=0, description="sim time the board starts moving, s (the goal image "
                                                          "is taken at t = 0 and the probes follow)")

    def tau(self, t: float) -> float:
        return max(0.0, t - self.start_s)

    def offset(self, t: float) -> tuple[np.ndarray, float]:
        """(board centre offset (2,) m in world x y, yaw offset rad) at sim time t."""
        raise NotImplementedError

    def peak_speed_m_s(self) -> float:
        """The largest speed of the board centre, m/s."""
        raise NotImplementedError

    def peak_yaw_rate_rad_s(self) -> float:
        return 0.0


class LinearMotion(_Motion):
    type: Literal["linear"]
    velocity_m_s: tuple[float, float] = Field(description="board velocity in world x y, m/s")
    yaw_rate_rad_s: float = Field(default=0.0, description="turn rate about the board normal, rad/s")

    def offset(self, t):
        tau = self.tau(t)
        return np.asarray(self.velocity_m_s, float) * tau, self.yaw_rate_rad_s * tau

    def peak_speed_m_s(self):
        return float(np.hypot(*self.velocity_m_s))

    def peak_yaw_rate_rad_s(self):
        return abs(self.yaw_rate_rad_s)


class CircularMotion(_Motion):
    type: Literal["circular"]
    radius_m: float = Field(gt=0, description="radius of the circle the board centre runs on, m (it starts on it)")
    period_s: float = Field(gt=0, description="time of one turn, s (counter-clockwise seen from above)")

    def offset(self, t):
        phase = 2 * math.pi * self.tau(t) / self.period_s
        return self.radius_m * np.array([math.cos(phase) - 1.0, math.sin(phase)]), 0.0

    def peak_speed_m_s(self):
        return 2 * math.pi * self.radius_m / self.period_s


class StopAndGoMotion(_Motion):
    type: Literal["stop_and_go"]
    velocity_m_s: tuple[float, float] = Field(description="board velocity while it moves, world x y, m/s")
    move_s: float = Field(gt=0, description="how long each move lasts, s")
    stop_s: float = Field(gt=0, description="how long each stop lasts, s")

    def offset(self, t):
        cycles, into = divmod(self.tau(t), self.move_s + self.stop_s)
        moved = cycles * self.move_s + min(into, self.move_s)
        return np.asarray(self.velocity_m_s, float) * moved, 0.0

    def peak_speed_m_s(self):
        return float(np.hypot(*self.velocity_m_s))


class RandomWalkMotion(_Motion):
    type: Literal["random_walk"]
    speed_m_s: float = Field(gt=0, description="RMS speed of the board centre, m/s")
    correlation_s: float = Field(default=2.0, gt=0, description="typical time over which the velocity turns, s")
    seed: int = Field(default=0, description="seed of the path (the same seed, the same path)")

    def _terms(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        rng = np.random.default_rng(self.seed)
        omega = 2 * math.pi * rng.uniform(0.5, 1.5, size=(2, RANDOM_WALK_TERMS)) / self.correlation_s
        phase = rng.uniform(0, 2 * math.pi, size=(2, RANDOM_WALK_TERMS))
        # each velocity sinusoid has RMS amplitude / sqrt(2); the 2 * K of them sum to speed_m_s RMS
        amplitude = np.full((2, RANDOM_WALK_TERMS), self.speed_m_s / math.sqrt(RANDOM_WALK_TERMS))
        return omega, phase, amplitude

    def offset(self, t):
        omega, phase, amplitude = self._terms()
        tau = self.tau(t)  # position: the integral of the velocity from tau = 0
        p = (amplitude / omega * (np.sin(omega * tau + phase) - np.sin(phase))).sum(axis=1)
        return p, 0.0

    def peak_speed_m_s(self):
        _, _, amplitude = self._terms()
        return float(np.hypot(*amplitude.sum(axis=1)))


TargetMotion = Annotated[LinearMotion | CircularMotion | StopAndGoMotion | RandomWalkMotion,
                         Field(discriminator="type")]

IMAGE_VELOCITY_STEP_S = 1e-3  # central differences over +-1 ms: exact for linear paths, ~1e-6 relative otherwise


def moved_board_pose(board_pose: np.ndarray, motion: _Motion | None, t: float) -> np.ndarray:
    """The board's pose (4, 4) in world at sim time t: `board_pose` shifted on the floor and
    turned about its own centre by the trajectory."""
    if motion is None:
        return board_pose
    (dx, dy), yaw = motion.offset(t)
    turn = transform((0.0, 0.0, 0.0), (0.0, 0.0, yaw))
    pose = np.array(board_pose, dtype=float)
    pose[:3, :3] = turn[:3, :3] @ board_pose[:3, :3]
    pose[:3, 3] = board_pose[:3, 3] + (dx, dy, 0.0)
    return pose


def follow_speed_limit_m_s(board_center_xy, robot_base_xyz, base_joint_limit_rad_s: float) -> float:
    """About the fastest board the arm can follow: the base joint at its limit carries the camera
    across the board at base_joint_limit times the board's distance from the base axis."""
    return base_joint_limit_rad_s * math.hypot(board_center_xy[0] - robot_base_xyz[0],
                                               board_center_xy[1] - robot_base_xyz[1])
