"""The lockstep schedule: one thread, a simulated clock, each stage run at its own period in a
fixed order (features, estimator, controller) — deterministic for a given pipeline and seed."""

from __future__ import annotations

from ..capabilities import Steppable
from ..config.model import PipelineConfig
from ..errors import ConfigError
from .joint_history import JointHistory
from .loop import ServoLoop
from .servo import FeatureSample
from .session import RunSession
from .timebase import SimulatedTime

EPS = 1e-9
HISTORY_SAMPLES = 256  # two states per control period: seconds of history, more than any frame's age


def run_lockstep(session: RunSession, config: PipelineConfig, loop: ServoLoop) -> None:
    if not isinstance(session.arm, Steppable):
        raise ConfigError.at("schedule.mode", f"lockstep needs a simulated arm; arm type {session.arm.name!r} "
                             "runs on the wall clock: use schedule.mode=realtime")
    clock = SimulatedTime(session.arm)
    schedule = config.schedule
    loop.prepare(clock)
    assert loop.estimate is not None, "prepare() initialises the estimate"
    periods = {"features": schedule.feature_period_s, "estimator": schedule.estimator_period_s,
               "controller": schedule.control_period_s}
    t0 = clock.now()
    ticks = dict.fromkeys(periods, 0)
    sample: FeatureSample | None = None
    history = JointHistory(HISTORY_SAMPLES)
    while not loop.finished:
        due_at = {stage: t0 + ticks[stage] * period for stage, period in periods.items()}
        now = min(due_at.values())
        with loop.timer.section("physics"):
            clock.wait(now - clock.now())
        if due_at["features"] <= now + EPS:
            ticks["features"] += 1
            frame = loop.read_frame(session.camera)
            history.add(session.arm.read_state())
            # paired with the joints at capture: a late frame (latency) shows where the arm was then
            fresh = loop.feature_tick(frame, history.state_at)
            if fresh is not None:  # None for a repeated frame: the last sample stays
                sample = fresh
        if due_at["estimator"] <= now + EPS:
            ticks["estimator"] += 1
            estimate = loop.estimator_tick(sample)
            if estimate is not None:
                loop.use_estimate(estimate)
        if due_at["controller"] <= now + EPS:
            ticks["controller"] += 1
            joints = session.arm.read_state()
            history.add(joints)
            with loop.timer.section("controller"):
                u, reason = loop.control(sample, loop.estimate, joints, now)
            sent = session.arm.send_velocity(u)
            loop.after_control(now, sample, joints, sent, reason)
            if loop.reprobe_requested:
                loop.reprobe(clock)
                sample = None
                t0, ticks = clock.now(), dict.fromkeys(periods, 0)
