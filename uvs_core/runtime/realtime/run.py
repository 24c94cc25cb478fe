"""The realtime schedule: the paper's structure of independent threads exchanging data through
shared memory (shared_state.py), each at its own fixed period on the wall clock.

    RealtimeRun (here)   the manager: staged start, re-probe and unwind pauses, shutdown
    workers.py           the thread bodies: arm, features, estimator, controller
    supervisor.py        spawns and joins the threads, keeps the first failure
    steps.py             the main thread records and judges each control step
    metrics.py           what the threads measured, and the timing report

Only the arm worker calls the arm driver while the threads run (through the one command path,
runtime/commands.py): a slow driver call (a serial round trip, a simulator lock held by a
render) then delays the next joint sample, not the controller.

On any way out (convergence, a RunAborted, SIGINT/SIGTERM turned into RunAborted, an exception
in any thread) the arm is halted at once (zero velocity, later commands dropped), every thread
is joined, the steps already computed are recorded, and a thread's exception is raised in the
main thread, where RunSession's exit path runs.
"""

from __future__ import annotations

import contextlib
import math
import sys
import time

from ...capabilities import OffloadableRendering, RealtimeSimulation
from ...config.model import PipelineConfig
from ...errors import ConfigError, DeviceError
from ...records import JacobianEstimate
from ..joint_history import JointHistory
from ..safety import COMMAND_HOLD_PERIODS
from ..servo_run import ServoRun
from ..session import RunSession
from .clock import MonotonicClock, SimulatorClock
from .metrics import RealtimeMetrics
from .periodic import CONTROLLER_SPIN_S, PeriodicTicker
from .shared_state import SharedState
from .steps import ControlSteps
from .supervisor import ThreadSupervisor
from .thread_priority import ARM_PRIORITY, CONTROLLER_PRIORITY
from .workers import JointPairing, arm_worker, controller_worker, estimator_worker, features_worker

# Python hands the GIL to a waiting thread after this long (default 5 ms): the controller waking
# for its tick waits at most this for pure-Python work elsewhere (C code that keeps the GIL, such
# as a SAPIEN render call, is not preempted at all).
SWITCH_INTERVAL_S = 0.001
# The feature thread's grab starts this long after the controller's release, so a render that
# keeps the GIL runs in the controller's idle time rather than across its wake-up (when the
# periods are equal or multiples; otherwise the phases drift and the offset only helps sometimes).
FEATURE_PHASE_S = 0.002
JOINT_SAMPLES_PER_PERIOD = 4  # joint samples per (shortest of control, feature) period
MIN_JOINT_PERIOD_S = 0.002
FIRST_VALUE_TIMEOUT_S = 10.0  # first joint state / first features (a first render can be slow)


def run_realtime(session: RunSession, config: PipelineConfig, run: ServoRun) -> None:
    if isinstance(session.camera, OffloadableRendering):
        session.camera.offload_rendering()
    clock = start_data_clock(session, config.schedule.rate_factor)
    estimate = run.prepare(clock)  # goal, start and probes before any thread starts
    RealtimeRun(session, config, run, clock, estimate).run()


def start_data_clock(session: RunSession, rate_factor: float):
    """Start a simulator's realtime thread and return the clock data is stamped with."""
    arm = session.arm
    if isinstance(arm, RealtimeSimulation):
        if not hasattr(arm, "sim_time"):
            raise ConfigError.at("schedule.mode", f"arm type {arm.name!r} runs in realtime but has no sim_time to "
                                 "timestamp its data with")
        arm.start_realtime(rate_factor)
        return SimulatorClock(arm, rate_factor)
    if rate_factor != 1.0:
        raise ConfigError.at("schedule.rate_factor", f"arm type {arm.name!r} moves on the wall clock; "
                             "only a simulated arm can run at rate_factor != 1")
    return MonotonicClock()


class RealtimeRun:
    """The manager: builds the shared state, starts the workers in data-flow order, records their
    steps, pauses them for re-probes and shuts them down (see ThreadSupervisor)."""

    def __init__(self, session: RunSession, config: PipelineConfig, run: ServoRun, clock, estimate: JacobianEstimate):
        self.session, self.config, self.servo, self.clock = session, config, run, clock
        self.estimate = estimate  # the estimate the threads start from: J0, or the re-probed one
        schedule = config.schedule
        wall = 1.0 / clock.rate_factor  # wall seconds per data second
        joint_period = max(MIN_JOINT_PERIOD_S, min(schedule.control_period_s, schedule.feature_period_s) * wall
                           / JOINT_SAMPLES_PER_PERIOD)
        self.metrics = RealtimeMetrics({"arm": joint_period, "features": schedule.feature_period_s * wall,
                                        "estimator": schedule.estimator_period_s * wall,
                                        "controller": schedule.control_period_s * wall},
                                       clock.rate_factor, SWITCH_INTERVAL_S)
        # enough history to pair any frame the controller would still accept
        self.history = JointHistory(64 + math.ceil(2 * schedule.max_feature_age_s / (joint_period / wall)))
        self.state = SharedState()
        self.pairing = JointPairing(self.history, self.state.joints, 2 * joint_period, self.metrics.joint_pairing)
        self.steps = ControlSteps(run, self.metrics)
        self.supervisor = ThreadSupervisor(on_failure=run.commands.halt)
        self.epoch = time.perf_counter()  # the threads' common release grid (see periodic.py)

    def run(self) -> None:
        supervisor = self.supervisor
        try:
            with gil_switch_interval(SWITCH_INTERVAL_S):
                self._run_until_stopped()
        finally:
            self.servo.report_schedule_timing(self.metrics.report(self.servo.commands, supervisor.failed_thread,
                                                                  supervisor.not_joined))
        supervisor.raise_failure()

    def _run_until_stopped(self) -> None:
        try:
            while True:
                self._start_workers()
                self.steps.record_until(self.supervisor.stop)
                if not self._pause_for_reprobe():
                    break
                # the threads are joined: the main thread owns the drivers
                latest = self.state.estimate.latest()
                assert latest is not None, "the threads start from a published estimate"
                verdict = self.steps.verdict
                if verdict.unwind:  # the estimate stays as it was
                    verdict = self.servo.unwind(self.clock, verdict)
                    if verdict.ends_run:
                        self.servo.end(verdict)
                        break
                    self.estimate = latest.value
                else:
                    self.estimate = self.servo.reprobe(self.clock) or latest.value
        except BaseException:
            self._shutdown()  # keeps going through a second Ctrl-C; the first error is the one raised
            raise
        late_interrupt = self._shutdown()
        if late_interrupt is not None:
            raise late_interrupt

    def _start_workers(self) -> None:
        """In data-flow order, each once its inputs exist: the controller's first tick then has
        a fresh joint state, fresh features and J0 (or the re-probed J_hat), instead of
        commanding zero 'for lack of features' or acting on values from before a re-probe."""
        supervisor, state, run, metrics = self.supervisor, self.state, self.servo, self.metrics
        schedule = self.config.schedule
        supervisor.restart()
        self.history.clear()  # no frame after a pause is paired with joints from before it
        arm_ticker = self._ticker("arm", phase_s=metrics.threads["arm"].period_s / 2)  # off the controller's release
        hold_s = COMMAND_HOLD_PERIODS * schedule.control_period_s / self.clock.rate_factor
        supervisor.spawn("arm", arm_worker, run.commands, self.history, state, arm_ticker, hold_s, metrics,
                         ARM_PRIORITY if schedule.os_priority else None)
        if not supervisor.await_newer(state.joints, "a joint state from the arm", FIRST_VALUE_TIMEOUT_S):
            return
        state.estimate.publish(self.estimate, self.clock.now())
        supervisor.spawn("features", features_worker, run, self.session.camera, self.pairing, state,
                         self._ticker("features", phase_s=FEATURE_PHASE_S), self.clock, metrics)
        if not supervisor.await_newer(state.features, "features of a first frame", FIRST_VALUE_TIMEOUT_S):
            return
        supervisor.spawn("estimator", estimator_worker, run, state,
                         self._ticker("estimator", phase_s=metrics.threads["controller"].period_s / 2))
        supervisor.spawn("controller", controller_worker, run, state,
                         self._ticker("controller", spin_s=CONTROLLER_SPIN_S), self.clock, self.steps, metrics,
                         CONTROLLER_PRIORITY if schedule.os_priority else None)

    def _ticker(self, name: str, spin_s: float = 0.0, phase_s: float = 0.0) -> PeriodicTicker:
        return PeriodicTicker(self.metrics.threads[name], self.supervisor.stop, spin_s, self.epoch, phase_s)

    def _pause_for_reprobe(self) -> bool:
        """When the judge asked for a re-probe: stop and join the threads and record their last
        steps; True if the re-probe should go ahead."""
        supervisor = self.supervisor
        if not (self.steps.verdict.reprobe or self.steps.verdict.unwind) or supervisor.failure is not None:
            return False
        supervisor.stop.set()
        supervisor.join()
        if supervisor.not_joined:
            raise DeviceError(f"realtime: cannot re-probe, threads still running: {', '.join(supervisor.not_joined)}")
        self._drain("not sent: paused to re-probe")
        self.metrics.pause()
        return not self.steps.verdict.ends_run

    def _shutdown(self) -> BaseException | None:
        """Halt the arm, join every thread, record what the controller computed."""
        return self.supervisor.shutdown(self.servo.commands.halt, lambda: self._drain("not sent: the run was stopping"))

    def _drain(self, unsent_reason: str) -> None:
        sent = self.state.sent.latest()
        self.steps.drain(sent.value if sent is not None else 0, unsent_reason)


@contextlib.contextmanager
def gil_switch_interval(seconds: float):
    previous = sys.getswitchinterval()
    sys.setswitchinterval(seconds)
    try:
        yield
    finally:
        sys.setswitchinterval(previous)
