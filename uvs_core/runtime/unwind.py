"""Unwinding: turn one revolute joint by 2 pi, away from the limit that blocks it.

The arm ends in the pose it started the turn from, so nothing needs calibrating: the goal, J_hat
and the estimator's state stay as they were (no increment is fed during the turn, and the
chain of increments is broken across it). The camera is read throughout: where the points
leave the image during the turn the outcome says so (and the extractor is reset so it finds
them afresh); the turn is over once every point is seen again, or it fails when they do not
come back within schedule.feature_loss_timeout_s.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np

from ..config.model import PipelineConfig
from .commands import ArmCommands
from .sampler import FeatureSampler
from .session import RunSession

log = logging.getLogger("uvs")

ARRIVED_RAD = 1e-3  # close enough to the end of the turn: the pose differs by less than the servo corrects
TURN_TIME_FACTOR = 4.0  # the turn's step bound, as a multiple of its time at full speed (a bug, not a slow arm)


@dataclass
class UnwindOutcome:
    """How a turn went: joint index, positions before and after (rad), its duration on the run's
    clock (s), frames with a point lost and why, and why the points were not back at its end."""

    joint: int
    from_rad: float
    to_rad: float
    duration_s: float = 0.0
    frames_lost: int = 0
    lost_reason: str | None = None
    lost_at_end: str | None = None

    def as_dict(self) -> dict:
        return {"unwound_from_rad": self.from_rad, "unwound_to_rad": self.to_rad, "unwind_s": self.duration_s,
                "frames_lost_during_unwind": self.frames_lost, "lost_reason": self.lost_reason,
                "points_back": self.lost_at_end is None}


def turn_joint(commands: ArmCommands, session: RunSession, sampler: FeatureSampler, clock,
               config: PipelineConfig, joint: int, turn_rad: float) -> UnwindOutcome:
    """Turn `joint` by `turn_rad` from where it is (the arm at rest), then wait for the points."""
    dt = config.schedule.control_period_s
    speed = min(config.task.limits.unwind_speed_rad_s, float(session.arm.velocity_limits[joint]))
    a_max = config.safety.max_acceleration_rad_s2
    start_q = commands.read_state().q[joint]
    target = start_q + turn_rad
    outcome = UnwindOutcome(joint, float(start_q), float(target))
    t0 = clock.now()
    log.info("unwinding joint %d from %.3f to %.3f rad", joint + 1, start_q, target)
    for _ in range(int(TURN_TIME_FACTOR * abs(turn_rad) / (speed * dt)) + 100):
        q = commands.read_state().q
        remaining = target - q[joint]
        if abs(remaining) < ARRIVED_RAD:
            break
        # no faster than can still stop at the end of the turn (the guard ramps the rest)
        v = min(speed, abs(remaining) / dt, math.sqrt(2.0 * a_max * abs(remaining)) if a_max else math.inf)
        u = np.zeros(session.arm.n_joints)
        u[joint] = math.copysign(v, remaining)
        commands.send(u, q, "unwind")
        clock.wait(dt)
        _watch(session, sampler, outcome)
    commands.stop()
    outcome.to_rad = float(commands.read_state().q[joint])
    if outcome.frames_lost:
        log.warning("the points left the image while unwinding joint %d (%s); waiting for them to come back",
                    joint + 1, outcome.lost_reason)
        session.features.reset()
    outcome.lost_at_end = _wait_for_points(session, sampler, clock, config)
    outcome.duration_s = clock.now() - t0
    return outcome


def _watch(session: RunSession, sampler: FeatureSampler, outcome: UnwindOutcome) -> None:
    """Read a frame during the turn; count it when a point is lost (no estimator sees it)."""
    features = sampler.features.extract(session.camera.read())
    if not features.all_valid:
        outcome.frames_lost += 1
        outcome.lost_reason = outcome.lost_reason or features.lost_reason or "a point not found"


def _wait_for_points(session: RunSession, sampler: FeatureSampler, clock, config: PipelineConfig) -> str | None:
    """None once a frame shows every point; else why not, after schedule.feature_loss_timeout_s."""
    schedule = config.schedule
    reason = None
    for _ in range(max(1, math.ceil(schedule.feature_loss_timeout_s / schedule.feature_period_s))):
        features = sampler.features.extract(session.camera.read())
        if features.all_valid:
            return None
        reason = features.lost_reason or "a point not found"
        clock.wait(schedule.feature_period_s)
    return (f"the points were not all in view within schedule.feature_loss_timeout_s "
            f"({schedule.feature_loss_timeout_s} s) after the turn: {reason}")
