"""The bodies of the realtime threads. Each reads the signals it needs and publishes its own
(shared_state.py), and runs until its ticker's stop event is set.

    arm_worker         forwards each new command, samples the joint state (a few per control period)
    features_worker    frame -> features, paired with the joint state at the frame's capture time
    estimator_worker   the Increment between the latest feature samples -> J_hat
    controller_worker  Algorithm 2: read the latest features and J_hat, compute u, publish it
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from ...errors import DeviceError
from ...records import JointState
from ...stages import CameraDriver
from ..commands import ArmCommands
from ..joint_history import JointHistory
from ..servo_run import ServoRun
from .metrics import RealtimeMetrics
from .periodic import PeriodicTicker
from .shared_state import SharedState, Signal
from .steps import ControlStep, ControlSteps
from .thread_priority import raise_thread_priority


def arm_worker(commands: ArmCommands, history: JointHistory, state: SharedState, ticker: PeriodicTicker,
               hold_s: float, metrics: RealtimeMetrics, priority: int | None) -> None:
    """Forward each new command as soon as it is published; sample the joint state once per tick."""
    if priority is not None:
        raise_thread_priority(ticker.stats, priority)
    relay = CommandRelay(commands, state, hold_s, metrics)
    for started in ticker.ticks(while_waiting=relay.forward_until):
        joints = commands.read_state()
        history.add(joints)
        state.joints.publish(joints, joints.timestamp)
        ticker.done(started)


class CommandRelay:
    """Between the arm's joint samples: the controller's commands to the arm, and a stop when
    the controller falls silent for `hold_s` (wall seconds) while the arm moves. The stop goes
    through the command path like any command, so the controller's next command is ramped from
    rest, not from the speed before the silence. `clock` is the wall clock (a test's own)."""

    def __init__(self, commands: ArmCommands, state: SharedState, hold_s: float, metrics: RealtimeMetrics,
                 clock: Callable[[], float] = time.perf_counter):
        self.commands, self.state, self.hold_s, self.metrics, self.clock = commands, state, hold_s, metrics, clock
        self.seen = state.command.latest_seq()  # commands from before a re-probe are not sent again
        self.moving_since: float | None = None  # when the last non-zero command was sent

    def forward_until(self, deadline: float) -> None:
        command = self.state.command.wait_newer(self.seen, max(0.0, deadline - self.clock()))
        if command is not None:
            self.metrics.commands_superseded += command.seq - self.seen - 1  # published while a driver call ran
            self.seen = command.seq
            sent = self.commands.forward(command.value)
            if sent is not None:
                self.metrics.command_latency.append(self.clock() - command.published_at)
                self.state.sent.publish(command.seq, command.timestamp)
                self.moving_since = self.clock() if np.any(sent) else None
        elif self.moving_since is not None and self.clock() - self.moving_since > self.hold_s:
            silent_ms = (self.clock() - self.moving_since) * 1000.0
            self.commands.forward(self.commands.safety_zero(f"no command for {silent_ms:.0f} ms", cause="watchdog"))
            self.metrics.watchdog_stops += 1
            self.moving_since = None


def features_worker(run: ServoRun, camera: CameraDriver, pairing: JointPairing, state: SharedState,
                    ticker: PeriodicTicker, clock, metrics: RealtimeMetrics) -> None:
    for started in ticker:
        frame = run.read_frame(camera)
        estimate = state.estimate.latest()  # the outlier gate predicts with the latest estimate
        sample = run.sampler.sample(frame, pairing.joints_at, estimate.value if estimate is not None else None)
        if sample is None:
            ticker.done(started, worked=False)
            continue
        state.features.publish(sample, frame.timestamp)
        metrics.feature_pipeline.append(clock.now() - frame.timestamp)
        ticker.done(started)


class JointPairing:
    """The joint state at a frame's capture time, interpolated in the arm's history (see
    joint_history.py), counting how each was obtained. A frame newer than every sample waits
    up to `wait_s` for the next one, so it is bracketed."""

    def __init__(self, history: JointHistory, joints: Signal, wait_s: float, counts: dict[str, int]):
        self.history, self.joints, self.wait_s, self.counts = history, joints, wait_s, counts

    def joints_at(self, t: float) -> JointState:
        paired = self.history.at(t)
        if paired is not None and paired.how == "after_newest":
            self.joints.wait_newer(self.joints.latest_seq(), self.wait_s)
            paired = self.history.at(t)
        if paired is None:
            raise DeviceError("realtime: no joint state to pair with a frame")
        self.counts[paired.how] = self.counts.get(paired.how, 0) + 1
        return paired.state


def estimator_worker(run: ServoRun, state: SharedState, ticker: PeriodicTicker) -> None:
    seen = state.features.latest_seq()  # no increment across a re-probe
    for started in ticker:
        latest = state.features.latest()
        if latest is None or latest.seq == seen:
            ticker.done(started, worked=False)
            continue
        seen = latest.seq
        estimate = run.feed.offer(latest.value)
        if estimate is not None:
            state.estimate.publish(estimate, estimate.timestamp)
        ticker.done(started)


def controller_worker(run: ServoRun, state: SharedState, ticker: PeriodicTicker, clock, steps: ControlSteps,
                      metrics: RealtimeMetrics, priority: int | None) -> None:
    """Algorithm 2: t0 = now; latest features and J_hat; u within the limits; publish it for the
    arm thread; wait T_c - elapsed."""
    if priority is not None:
        raise_thread_priority(ticker.stats, priority)
    for started in ticker:
        now = clock.now()
        features, estimate, joints = state.features.latest(), state.estimate.latest(), state.joints.latest()
        # the run starts this thread once a joint state and an estimate were published
        assert estimate is not None and joints is not None
        sample = features.value if features is not None else None
        with run.timer.section("controller"):
            command = run.command(sample, estimate.value, joints.value, now)
        published = state.command.publish(command, now)
        steps.put(ControlStep(now, sample, joints.value, command.u, command.reason, estimate.value, published.seq,
                              command.position_limited))
        if sample is not None:
            metrics.feature_use.append(now - sample.features.timestamp)
        ticker.done(started)
