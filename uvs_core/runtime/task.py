"""Before servoing: teach the goal features f*, go to the start, execute the estimator's probes."""

from __future__ import annotations

import logging
from dataclasses import dataclass, replace

import numpy as np

from ..capabilities import Placeable
from ..config.model import ScheduleConfig, TaskConfig
from ..errors import ConfigError, RunAborted
from ..records import Features, GroundTruth, Increment, JointState
from .sampler import FeatureSampler
from .session import RunSession

log = logging.getLogger("uvs")


@dataclass(frozen=True)
class Goal:
    f_star: np.ndarray  # (m,) px
    truth: GroundTruth | None  # the simulator's view of the goal pose, for scoring
    jacobian: np.ndarray | None = None  # J* (m, n) px/rad probed at the goal pose, when the controller uses it
    probes: tuple[Increment, ...] = ()  # the moves J* was measured from
    probe_time_s: float = 0.0  # time spent probing at the goal (reported apart from the servo time)
    image_size: tuple[int, int] | None = None  # (w, h) px of the goal image, when taught from a pose


# A camera with latency delivers a few frames from before the arm came to rest (~15 at 30 Hz and
# 0.5 s); many more means the frames and the joint states are not stamped on one clock.
MAX_STALE_FRAMES = 200


def _placeable(session: RunSession, key: str) -> Placeable:
    if not isinstance(session.arm, Placeable):
        raise ConfigError.at(key, f"arm type {session.arm.name!r} cannot be placed at joint positions "
                             "(only a simulated arm can); give task.desired.features and omit task.start.joints")
    return session.arm


def grab_at_rest(session: RunSession, sampler: FeatureSampler, clock, period_s: float,
                 moved_within_s: float = 0.0) -> tuple[Features, JointState, tuple[int, int]]:
    """The features of the next frame for an arm at rest (with the joint state read after it and
    the image size (w, h)): skips frames captured before now (a camera with
    latency still delivers frames of the arm moving, or of where it was before a place()), so
    that the frame shows the arm where the joint state says it is. After a stale frame it waits a
    frame period on the run's clock: in lockstep only the clock brings a newer frame.

    moved_within_s > 0: the arm moved since the last frame measured, so a frame with that frame's
    very image is a frozen camera's (it stamps an old image as new): skipped too, for up to
    moved_within_s, after which it is taken (a move too small to change a pixel)."""
    since = session.arm.read_state().timestamp  # the data clock frames are stamped with
    started = clock.now()
    for _ in range(MAX_STALE_FRAMES):
        frame = session.camera.read()
        frozen = clock.now() - started < moved_within_s and sampler.rest_image.repeated_by(frame)
        if frame.timestamp >= since and not frozen:
            return _measure(session, sampler, frame)
        clock.wait(period_s)
    raise RunAborted(f"camera {session.camera.name!r}: {MAX_STALE_FRAMES} frames in a row were captured before "
                     f"the arm came to rest (frame timestamps and joint-state timestamps on different clocks?)")


def _measure(session: RunSession, sampler: FeatureSampler, frame) -> tuple[Features, JointState, tuple[int, int]]:
    """The frame's features, the joint state read now, and the image size (w, h)."""
    state = session.arm.read_state()
    height, width = frame.image.shape[:2]
    return sampler.measure_at_rest(frame), state, (width, height)


def teach_goal(session: RunSession, sampler: FeatureSampler, task: TaskConfig, clock, schedule: ScheduleConfig) -> Goal:
    """f* from task.desired; with `from_joints`, also J* probed there when the controller uses it
    (teach-by-showing puts the arm at the goal anyway)."""
    m = 2 * session.features.n_points
    wants_jacobian = session.controller.uses_goal_jacobian
    if task.desired.features is not None:
        if wants_jacobian:
            raise ConfigError.at("controller", f"{session.controller.name!r} uses the goal Jacobian, which is "
                                 "probed at the goal pose: give task.desired.from_joints instead of "
                                 "task.desired.features")
        f_star = np.asarray(task.desired.features, float)
        if f_star.shape != (m,):
            raise ConfigError.at("task.desired.features",
                                 f"expected {m} numbers (u, v of {m // 2} points), got {f_star.size}")
        return Goal(f_star, None)
    arm = _placeable(session, "task.desired.from_joints")
    assert task.desired.from_joints is not None, "DesiredFeatures validates that one of the two is given"
    arm.place(_joints(task.desired.from_joints, session, "task.desired.from_joints"))
    session.features.reset()
    features, _, size = grab_at_rest(session, sampler, clock, schedule.feature_period_s)
    if not features.all_valid:
        raise RunAborted(f"goal image at task.desired.from_joints: {features.lost_reason}")
    truth = session.truth.ground_truth() if session.truth else None
    goal = Goal(features.f.copy(), truth, image_size=size)
    if wants_jacobian:
        goal = _probe_goal_jacobian(session, sampler, clock, schedule, task, goal)
    session.features.reset()
    return goal


def _probe_goal_jacobian(session: RunSession, sampler: FeatureSampler, clock, schedule: ScheduleConfig,
                         task: TaskConfig, goal: Goal) -> Goal:
    from ..jacobian import least_squares_jacobian
    n = session.arm.n_joints
    started = clock.now()
    # Central differences, each joint by +step and by -step: the image map's curvature cancels, so
    # the step can be large enough that the measurement error does not swamp J*'s weakest
    # directions (a direction the pseudo-inverse drops is an error the law can never remove).
    moves = [sign * task.goal_probe_step_rad * axis for axis in np.eye(n) for sign in (1.0, -1.0)]
    probes = execute_probes(session, sampler, clock, moves, schedule)
    try:
        J_star = least_squares_jacobian(goal.f_star.size, n, probes, "goal Jacobian")
    except ValueError as exc:
        raise RunAborted(f"probing the goal Jacobian at task.desired.from_joints: {exc}") from None
    return replace(goal, jacobian=J_star, probes=tuple(probes), probe_time_s=clock.now() - started)


def go_to_start(session: RunSession, task: TaskConfig) -> None:
    if task.start.joints is not None:
        _placeable(session, "task.start.joints").place(_joints(task.start.joints, session, "task.start.joints"))
    session.features.reset()


def _joints(values: list[float], session: RunSession, key: str) -> np.ndarray:
    q = np.asarray(values, float)
    if q.shape != (session.arm.n_joints,):
        raise ConfigError.at(key, f"expected {session.arm.n_joints} joint angles (rad), got {q.size}")
    return q


def _border_distance(features: Features, size: tuple[int, int]) -> float:
    """Smallest distance, px, of any point to the image border."""
    points = features.points
    width, height = size
    return float(min(points.min(), (width - points[:, 0]).min(), (height - points[:, 1]).min()))


def execute_probes(session: RunSession, sampler: FeatureSampler, clock, moves: list[np.ndarray],
                   schedule: ScheduleConfig) -> list[Increment]:
    """Move by each dq in turn and back, measuring the Increment from rest to rest. A move is cut short, safely, as soon
    as a point is lost or comes within schedule.probe_margin_px of the border (closer than it
    started); a move that cannot start at all is tried in the opposite direction."""
    probes = []
    for index, dq in enumerate(moves):
        step = np.asarray(dq, float)
        probe = _probe(session, sampler, clock, step, schedule, index)
        if probe is None:
            step = -step
            probe = _probe(session, sampler, clock, step, schedule, index)
        for _ in range(PROBE_ATTEMPTS - 1):
            if probe is None or not np.array_equal(probe.f1, probe.f0):
                break
            log.warning("exploratory move %d: the image after the move was the image before it (a frozen "
                        "camera?); moving again", index + 1)
            probe = _probe(session, sampler, clock, step, schedule, index)  # the direction that could move
        if probe is not None:
            probes.append(probe)
    return probes


# Tries of an exploratory move whose features came back bit-identical although the joints moved:
# no new image shows exactly the same sub-pixel centroids, so the camera repeated an old one.
PROBE_ATTEMPTS = 3


def _grab_all_points_at_rest(session: RunSession, sampler: FeatureSampler, clock, schedule: ScheduleConfig):
    """grab_at_rest, again each frame period while a point is missing (the extractor reset), for
    up to schedule.feature_loss_timeout_s on the run's clock: a dot hidden for a moment (a hand, a
    glitch) while the arm stands still before a probe is waited for, as it is while servoing."""
    started = clock.now()
    grabbed = grab_at_rest(session, sampler, clock, schedule.feature_period_s, schedule.feature_loss_timeout_s)
    if not grabbed[0].all_valid:
        log.warning("at rest before an exploratory move: %s; waiting up to %g s", grabbed[0].lost_reason,
                    schedule.feature_loss_timeout_s)
    while not grabbed[0].all_valid and clock.now() - started < schedule.feature_loss_timeout_s:
        # At rest the dots are found afresh rather than tracked: a tracker that lost its dots
        # predicts them from motion that has stopped (the labels come from the cue either way).
        session.features.reset()
        clock.wait(schedule.feature_period_s)
        grabbed = grab_at_rest(session, sampler, clock, schedule.feature_period_s)
    return grabbed


def _probe(session: RunSession, sampler: FeatureSampler, clock, dq: np.ndarray, schedule: ScheduleConfig, index: int):
    """One exploratory move and back; the Increment measured, or None if no step could be taken."""
    period = schedule.control_period_s
    chunks = max(1, round(schedule.probe_duration_s / period))
    start, q0, size = _grab_all_points_at_rest(session, sampler, clock, schedule)
    if not start.all_valid:
        raise RunAborted(f"before exploratory move {index + 1}: {start.lost_reason} (waited "
                         f"schedule.feature_loss_timeout_s, {schedule.feature_loss_timeout_s} s, at rest)")
    margin = min(schedule.probe_margin_px, _border_distance(start, size))
    duration = chunks * period
    velocity = dq / duration
    session.commands.send_at_present(velocity, "probe")
    # Timed on the clock rather than by counting waits: in realtime every grab takes a frame's
    # time (a render, a camera frame) while the arm keeps moving.
    started = clock.now()
    end, q1 = start, q0
    # The move's last image repeated the one before: the camera may be stamping an old image as
    # new, so the end is measured on a new image at rest. An image repeated earlier in the move (a
    # dropped frame) says nothing of the end: a later new image showed the arm moving, and at rest
    # the camera rightly repeats the last image of the move.
    frozen = False
    while clock.now() - started < duration - 1e-9:
        clock.wait(min(period, duration - (clock.now() - started)))
        frame = session.camera.read()
        frozen = sampler.rest_image.repeated_by(frame)
        features, state, _ = _measure(session, sampler, frame)
        if not features.all_valid or _border_distance(features, size) < margin:
            break
        end, q1 = features, state
    session.commands.stop()
    moved_s = clock.now() - started
    clock.wait(period)  # let the arm come to rest before the way back
    if q1 is not q0:  # measure the end at rest, where a frame and the joint state read after it agree
        wait_for_new_image_s = schedule.feature_loss_timeout_s if frozen else 0.0
        rest, q_rest, _ = grab_at_rest(session, sampler, clock, schedule.feature_period_s, wait_for_new_image_s)
        if rest.all_valid:
            end, q1 = rest, q_rest
    session.commands.send_at_present(-velocity, "probe")
    clock.wait(moved_s)  # back for as long as it went
    session.commands.stop()
    clock.wait(period)
    if q1 is q0:
        return None
    return Increment.between(q0.q, start.f, start.timestamp, q1.q, end.f, end.timestamp)
