"""The lockstep schedule: one thread, a simulated clock, each stage run at its own period in a
fixed order (features, estimator, controller) — deterministic for a given pipeline and seed."""

from __future__ import annotations

import math

from ..capabilities import Steppable
from ..config.model import PipelineConfig
from ..errors import ConfigError
from .joint_history import JointHistory
from .servo import FeatureSample
from .servo_run import ServoRun
from .session import RunSession
from .timebase import SimulatedTime

EPS = 1e-9
HISTORY_S = 2.5  # joint states kept to pair a frame with the joints at its capture, s, beyond latency


def joint_history(config: PipelineConfig) -> JointHistory:
    """The joint states of the last HISTORY_S s plus the fault camera's latency: a frame that late
    is still paired with the joints at its capture, not the oldest ones kept."""
    schedule, latency = config.schedule, config.faults.camera.latency
    seconds = HISTORY_S + (latency.delay_s if latency.on else 0.0)
    states_per_s = 1.0 / schedule.feature_period_s + 1.0 / schedule.control_period_s  # one added at each
    return JointHistory(math.ceil(seconds * states_per_s))


def run_lockstep(session: RunSession, config: PipelineConfig, run: ServoRun) -> None:
    if not isinstance(session.arm, Steppable):
        raise ConfigError.at("schedule.mode", f"lockstep needs a simulated arm; arm type {session.arm.name!r} "
                             "runs on the wall clock: use schedule.mode=realtime")
    clock = SimulatedTime(session.arm)
    schedule = config.schedule
    estimate = run.prepare(clock)
    periods = {"features": schedule.feature_period_s, "estimator": schedule.estimator_period_s,
               "controller": schedule.control_period_s}
    t0 = clock.now()
    ticks = dict.fromkeys(periods, 0)
    sample: FeatureSample | None = None
    history = joint_history(config)
    while True:
        due_at = {stage: t0 + ticks[stage] * period for stage, period in periods.items()}
        now = min(due_at.values())
        with run.timer.section("physics"):
            clock.wait(now - clock.now())
        if due_at["features"] <= now + EPS:
            ticks["features"] += 1
            frame = run.read_frame(session.camera)
            history.add(session.arm.read_state())
            # paired with the joints at capture: a late frame (latency) shows where the arm was then
            fresh = run.sampler.sample(frame, history.state_at, estimate)
            if fresh is not None:  # None for a repeated frame: the last sample stays
                sample = fresh
        if due_at["estimator"] <= now + EPS:
            ticks["estimator"] += 1
            estimate = run.feed.offer(sample) or estimate
        if due_at["controller"] <= now + EPS:
            ticks["controller"] += 1
            joints = session.arm.read_state()
            history.add(joints)
            with run.timer.section("controller"):
                command = run.command(sample, estimate, joints, now)
            sent = run.commands.forward(command)
            assert sent is not None, "only ending the run halts the command path"
            verdict = run.end_step(now, sample, joints, sent, command.reason, estimate, command.position_limited)
            paused = verdict.reprobe or verdict.unwind  # the arm moves without samples: start afresh after
            if verdict.unwind:
                verdict = run.unwind(clock, verdict)
            if verdict.ends_run:
                run.end(verdict)
                return
            if verdict.reprobe:
                estimate = run.reprobe(clock) or estimate
            if paused:
                sample = None
                t0, ticks = clock.now(), dict.fromkeys(periods, 0)
