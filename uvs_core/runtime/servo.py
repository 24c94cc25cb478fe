"""What both schedules do at each estimator and controller tick, independent of threading."""

from __future__ import annotations

import collections
import dataclasses
from dataclasses import dataclass, field

import numpy as np

from ..config.model import ImagePathConfig
from ..records import ControlInput, Features, Increment, JacobianEstimate, JointState, clamp_preserving_direction
from ..stages import Controller, JacobianEstimator
from .excitation import Excitation
from .image_path import ImagePath


@dataclass(frozen=True)
class FeatureSample:
    """Features with the joint state at the moment their frame was captured. same_image: the
    frame's pixels were those of the frame before, bit for bit (a frozen sensor, or a scene that
    did not move)."""

    features: Features
    joints: JointState
    same_image: bool = False


class IncrementTracker:
    """Feeds the estimator one Increment between consecutive valid feature samples. A lost
    sample breaks the chain: the next increment starts from the next valid sample, never across
    the gap, and carries after_gap=True.

    A sample of the same image as the frame before is not fed either: from a frozen sensor that
    stamps an old image as new, pairing it with the joints of now would teach the estimator that
    the joints move nothing, so the next new image pairs with the last one that was new. With the
    joints still too, the image is a still scene's, as good as new: the chain moves on to it
    without an increment, so that the first increment after a pause spans one frame, not the whole
    pause (a target that starts to move after standing still is seen at its speed, not at the
    displacement of one frame spread over the pause).

    The estimates it returns have seq = the number of increments taken since the estimator was
    initialised (what the record and `uvs replay` pair estimates by) and the timestamp of the
    increment's later sample, whatever the plugin filled in. Every increment fed waits
    in `fed` until the recorder takes it (safe across threads: deque append/popleft are atomic).
    """

    def __init__(self, estimator: JacobianEstimator):
        self.estimator = estimator
        self.previous: FeatureSample | None = None
        self.gap = False
        self.count = 0
        self.unchanged = 0  # samples not fed because their image repeated the frame before
        self.fed: collections.deque[Increment] = collections.deque()

    def offer(self, sample: FeatureSample | None) -> JacobianEstimate | None:
        """Update with `sample` if it is new; return the new estimate or None."""
        if sample is None or sample is self.previous:
            return None
        if not sample.features.all_valid:
            self.break_chain()
            return None
        if sample.same_image:
            self.unchanged += 1
            if self.previous is not None and _still(self.previous.joints, sample.joints):
                self.previous = sample
            return None
        previous, self.previous = self.previous, sample
        if previous is None:
            return None
        increment = Increment.between(previous.joints.q, previous.features.f, previous.features.timestamp,
                                      sample.joints.q, sample.features.f, sample.features.timestamp, self.gap)
        self.gap = False
        estimate = self.estimator.update(increment)
        self.count += 1
        self.fed.append(increment)
        return dataclasses.replace(estimate, seq=self.count, timestamp=increment.t1)

    def break_chain(self) -> None:
        """The arm moved without samples (exploratory moves that did not replace the estimate):
        the next increment starts from the next sample, with after_gap."""
        self.gap = self.gap or self.previous is not None
        self.previous = None

    def take_fed(self) -> list[Increment]:
        """The increments fed since the last call, oldest first."""
        taken = []
        while self.fed:
            taken.append(self.fed.popleft())
        return taken


STILL_RAD = 1e-6  # joints that moved less than this (an arm at rest, a drive's jitter) change no image


def _still(before: JointState, after: JointState) -> bool:
    return float(np.max(np.abs(after.q - before.q))) < STILL_RAD


@dataclass
class Commander:
    """Turns the latest features, estimate and joint state into the command to send, the same
    way in both schedules: the controller's law, then the excitation dither, with a zero command
    and its reason whenever the inputs cannot be trusted.

    compensate_latency: give the controller the features moved on to the present by the joint
    motion since their frame was captured, f + J_hat (q_now - q_capture), instead of f as seen.
    A frame's age then stops acting as a delay inside the loop (which is what destabilises a
    proportional law on a slow camera); J_hat's error only scales the correction, which is small.
    With an estimate of the target's image velocity d_hat, the target's motion over the frame's
    age is added too: f + J_hat (q_now - q_capture) + d_hat (now - t_capture).
    """

    controller: Controller
    f_star: np.ndarray
    velocity_limits: np.ndarray
    position_limits: np.ndarray
    dt: float
    max_feature_age_s: float
    compensate_latency: bool = False
    goal_jacobian: np.ndarray | None = None
    excitation: Excitation | None = None
    path: ImagePathConfig | None = None
    image_size: tuple[int, int] | None = None
    planned: ImagePath | None = field(default=None, init=False)

    def command(self, sample: FeatureSample | None, estimate: JacobianEstimate, joints: JointState,
                now: float) -> tuple[np.ndarray, str | None]:
        """The command to send and, when it is zero for safety, why."""
        zero = np.zeros_like(self.velocity_limits)
        if sample is None:
            return zero, "no features yet"
        if not sample.features.all_valid:
            return zero, f"features lost: {sample.features.lost_reason}"
        age = now - sample.features.timestamp
        if age > self.max_feature_age_s:
            return zero, f"features stale: {age * 1000:.0f} ms old (limit {self.max_feature_age_s * 1000:.0f} ms)"
        f = sample.features.f
        if self.compensate_latency:
            f = f + estimate.J @ (joints.q - sample.joints.q)
            if estimate.target_velocity is not None:
                f = f + estimate.target_velocity * age
        f_star, goal_jacobian = self.f_star, self.goal_jacobian
        if self.path is not None:
            if self.planned is None:
                self.planned = ImagePath(f, self.f_star, self.path)
            f_star = self.planned.goal_for(f)
            if not self.planned.at_last:  # J* is f*'s Jacobian; at an intermediate goal J_hat stands in
                goal_jacobian = estimate.J
        inputs = ControlInput(f, f_star, estimate, joints, self.velocity_limits, self.position_limits, self.dt,
                              goal_jacobian, self.image_size)
        u = np.asarray(self.controller.command(inputs), dtype=float)
        if u.shape != zero.shape or not np.all(np.isfinite(u)):
            return zero, f"controller {self.controller.name!r} gave a non-finite or mis-shaped command {u.tolist()}"
        if self.excitation is not None:  # after the controller's own clamps; the arm's limits bound the sum
            u = clamp_preserving_direction(self.excitation.apply(u, self.controller.error_norm(f, self.f_star), now),
                                           self.velocity_limits)
        return u, None
