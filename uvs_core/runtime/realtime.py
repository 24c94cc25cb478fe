"""The realtime schedule: the paper's structure of independent threads exchanging data through
shared memory, each at its own fixed period on the wall clock.

    arm thread        sends each new command, samples the joint state (a few per control period)
    features thread   frame -> features, paired with the joint state at the frame's capture time
    estimator thread  the Increment between the latest feature samples -> J_hat
    controller thread Algorithm 2: read the latest features and J_hat, compute u, publish it
    main thread       records each control step, decides convergence, handles signals

Only the arm thread touches the arm driver (through ArmPort, see arm_port.py): a slow driver call
(a serial round trip, a simulator lock held by a render) then delays the next joint sample, not
the controller. The main thread records, because after_control is slow (ground truth, JSON) and
may raise RunAborted, and because signals are delivered there.

On any way out (convergence, a RunAborted, SIGINT/SIGTERM turned into RunAborted, an exception
in any thread) the arm is halted at once (zero velocity, later commands dropped), every thread
is joined, the steps already computed are recorded, and a thread's exception is raised in the
main thread, where RunSession's exit path runs.
"""

from __future__ import annotations

import logging
import math
import queue
import sys
import threading
import time
from dataclasses import dataclass

import numpy as np

from ..capabilities import OffloadableRendering, RealtimeSimulation
from ..config.model import PipelineConfig
from ..errors import ConfigError, DeviceError, ExitCode, RunAborted
from ..records import JacobianEstimate, JointState, VelocityCommand
from .arm_port import ArmPort
from .joint_history import JointHistory
from .loop import ServoLoop
from .periodic import CONTROLLER_SPIN_S, PeriodicTicker, ThreadStats, next_slot
from .realtime_clock import MonotonicClock, SimulatorClock
from .realtime_report import LatencyLog, timing_report
from .safety import COMMAND_HOLD_PERIODS
from .servo import FeatureSample
from .session import RunSession
from .shared_state import SharedState
from .thread_priority import ARM_PRIORITY, CONTROLLER_PRIORITY, raise_to_fifo

log = logging.getLogger("uvs")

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
JOIN_TIMEOUT_S = 10.0  # all threads together; a camera read may block for a while
RECORD_POLL_S = 0.05


class StageThreadFailed(RunAborted):
    """A realtime thread raised: the message names the thread and the error (the cause chains it)."""

    def __init__(self, thread: str, error: BaseException):
        super().__init__(f"{thread} thread failed: {type(error).__name__}: {error}", exit_code=ExitCode.STAGE_FAILED)
        self.thread = thread


@dataclass(frozen=True)
class ControlStep:
    """What the controller thread hands the main (recording) thread after each tick."""

    now: float
    sample: FeatureSample | None
    joints: JointState
    u: np.ndarray
    reason: str | None
    estimate: JacobianEstimate
    command_seq: int


def run_realtime(session: RunSession, config: PipelineConfig, loop: ServoLoop) -> None:
    if isinstance(session.camera, OffloadableRendering):
        session.camera.offload_rendering()
    clock = start_data_clock(session, config.schedule.rate_factor)
    loop.prepare(clock)  # goal, start and probes before any thread starts
    RealtimeRun(session, config, loop, clock).run()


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
    def __init__(self, session: RunSession, config: PipelineConfig, loop: ServoLoop, clock):
        self.session, self.config, self.loop, self.clock = session, config, loop, clock
        schedule = config.schedule
        wall = 1.0 / clock.rate_factor  # wall seconds per data second
        joint_period = max(MIN_JOINT_PERIOD_S, min(schedule.control_period_s, schedule.feature_period_s) * wall
                           / JOINT_SAMPLES_PER_PERIOD)
        self.stats = {
            "arm": ThreadStats("arm", joint_period),
            "features": ThreadStats("features", schedule.feature_period_s * wall),
            "estimator": ThreadStats("estimator", schedule.estimator_period_s * wall),
            "controller": ThreadStats("controller", schedule.control_period_s * wall),
        }
        # enough history to pair any frame the controller would still accept
        capacity = 64 + math.ceil(2 * schedule.max_feature_age_s / (joint_period / wall))
        self.history = JointHistory(capacity)
        self.port = ArmPort(session.arm, self.history)
        self.state = SharedState()
        self.stop = threading.Event()
        self.latency = LatencyLog()
        self.pairing: dict[str, int] = {}
        self.steps: queue.Queue[ControlStep] = queue.Queue()
        self.steps_after_finish = 0
        self.last_sent_seq = 0
        self.commands_superseded = 0
        self.watchdog_stops = 0  # the controller was silent for COMMAND_HOLD_PERIODS: the arm thread stopped the arm
        self.failure: tuple[str, BaseException] | None = None
        self._failure_lock = threading.Lock()
        self.threads: list[threading.Thread] = []
        self.epoch = time.perf_counter()  # the threads' common release grid (see periodic.py)
        self.not_joined: list[str] = []

    # ----- lifecycle -----------------------------------------------------------------------------
    def run(self) -> None:
        previous_interval = sys.getswitchinterval()
        sys.setswitchinterval(SWITCH_INTERVAL_S)
        self.loop.stop_arm_with(self.port.halt)  # convergence stops the arm through the port's latch
        try:
            while True:
                self._start_threads()
                self._record_until_stopped()
                if not self._pause_for_reprobe():
                    break
                self.loop.reprobe(self.clock)  # the threads are joined: the main thread owns the drivers
        except BaseException:
            self._shutdown()  # keeps going through a second Ctrl-C; the first error is the one raised
            raise
        else:
            late_interrupt = self._shutdown()
            if late_interrupt is not None:
                raise late_interrupt
        finally:
            sys.setswitchinterval(previous_interval)
            self.loop.keep_schedule_timing(self.report())
        if self.failure is not None:
            name, error = self.failure
            if isinstance(error, RunAborted):
                raise error
            raise StageThreadFailed(name, error) from error

    def _start_threads(self) -> None:
        """In data-flow order, each once its inputs exist: the controller's first tick then has
        a fresh joint state, fresh features and J0 (or the re-probed J_hat), instead of
        commanding zero 'for lack of features' or acting on values from before a re-probe."""
        self.stop, self.threads = threading.Event(), []
        self._spawn("arm", self._arm_thread)
        if not self._await_newer(self.state.joints, "a joint state from the arm"):
            return
        now = self.clock.now()
        assert self.loop.estimate is not None, "prepare() initialises the estimate"
        self.state.estimate.publish(self.loop.estimate, now)
        self._spawn("features", self._features_thread)
        if not self._await_newer(self.state.features, "features of a first frame"):
            return
        self._spawn("estimator", self._estimator_thread)
        self._spawn("controller", self._controller_thread)

    def _pause_for_reprobe(self) -> bool:
        """When stall recovery asked for a re-probe (ServoLoop.reprobe_requested): stop and join
        the threads and record their last steps; True if the re-probe should go ahead."""
        loop = self.loop
        if not loop.reprobe_requested or loop.finished or self.failure is not None:
            return False
        self.stop.set()
        self._join_threads()
        if self.not_joined:
            raise DeviceError(f"realtime: cannot re-probe, threads still running: {', '.join(self.not_joined)}")
        self._drain_steps("not sent: paused to re-probe")
        for stats in self.stats.values():
            stats.pause()
        return not loop.finished

    def _spawn(self, name: str, body) -> None:
        def target():
            try:
                body()
            except BaseException as exc:  # noqa: BLE001 - every failure must reach the main thread
                self._fail(name, exc)

        thread = threading.Thread(target=target, name=f"uvs-{name}", daemon=True)
        self.threads.append(thread)
        thread.start()

    def _fail(self, name: str, error: BaseException) -> None:
        with self._failure_lock:
            if self.failure is None:
                self.failure = (name, error)
        self.port.halt()  # now, from this thread: the main thread may be busy recording
        self.stop.set()

    def _await_newer(self, signal, what: str) -> bool:
        """True once `signal` has a value newer than now; False if a thread failed meanwhile
        (run() raises it)."""
        deadline = time.perf_counter() + FIRST_VALUE_TIMEOUT_S
        seen = _seq(signal)
        while signal.wait_newer(seen, RECORD_POLL_S) is None:
            if self.stop.is_set():
                return False
            if time.perf_counter() > deadline:
                raise DeviceError(f"realtime: no {what} within {FIRST_VALUE_TIMEOUT_S:.0f} s")
        return True

    def _shutdown(self) -> BaseException | None:
        """Halt the arm, join every thread, record what the controller computed. Returns an
        exception raised meanwhile (a second signal) instead of letting it skip the rest."""
        late = None
        self.stop.set()
        for step in (self.port.halt, self._join_threads, lambda: self._drain_steps("not sent: the run was stopping")):
            try:
                step()
            except BaseException as exc:  # noqa: BLE001
                late = late or exc
        return late

    def _join_threads(self) -> None:
        deadline = time.perf_counter() + JOIN_TIMEOUT_S
        for thread in self.threads:
            thread.join(max(0.0, deadline - time.perf_counter()))
            if thread.is_alive() and thread.name not in self.not_joined:
                self.not_joined.append(thread.name)
                log.error("realtime: thread %s did not stop within %.0f s", thread.name, JOIN_TIMEOUT_S)

    # ----- recording (main thread) ---------------------------------------------------------------
    def _record_until_stopped(self) -> None:
        while not self.stop.is_set():
            try:
                step = self.steps.get(timeout=RECORD_POLL_S)
            except queue.Empty:
                continue
            self._record(step)
            if self.loop.finished or self.loop.reprobe_requested:
                self.stop.set()

    def _drain_steps(self, unsent_reason: str) -> None:
        """After the joins: steps computed but not yet recorded. A command that never reached
        the arm (the port was halted, or the arm thread stopped first) is recorded as the zero
        it was in effect, with `unsent_reason`."""
        while True:
            try:
                step = self.steps.get_nowait()
            except queue.Empty:
                return
            if step.command_seq > self.last_sent_seq:
                step = ControlStep(step.now, step.sample, step.joints, np.zeros_like(step.u),
                                   unsent_reason, step.estimate, step.command_seq)
            try:
                self._record(step)
            except RunAborted:
                return  # already stopping; the reason that stopped the run is the one reported

    def _record(self, step: ControlStep) -> None:
        if self.loop.finished:
            self.steps_after_finish += 1  # computed before the stop decision reached the controller
            return
        self.loop.use_estimate(step.estimate)  # the one the controller used
        self.loop.after_control(step.now, step.sample, step.joints, step.u, step.reason)

    # ----- threads -------------------------------------------------------------------------------
    def _arm_thread(self) -> None:
        """Send each new command as soon as it is published; sample the joint state periodically."""
        stats, state, port = self.stats["arm"], self.state, self.port
        self._raise_priority(stats, ARM_PRIORITY)
        seen = _seq(state.command)  # commands from before a re-probe are not sent again
        hold_s = COMMAND_HOLD_PERIODS * self.config.schedule.control_period_s / self.clock.rate_factor
        moving_since: float | None = None  # when the last non-zero command was sent
        # half a period off the grid: samples never fall on the controller's release
        next_sample = next_slot(self.epoch + stats.period_s / 2, time.perf_counter(), stats.period_s)
        while not self.stop.is_set():
            command = state.command.wait_newer(seen, max(0.0, next_sample - time.perf_counter()))
            if command is not None:
                self.commands_superseded += command.seq - seen - 1  # published while a driver call ran
                seen = command.seq
                if port.send_velocity(command.value.u) is not None:
                    self.last_sent_seq = command.seq
                    self.latency.command.append(time.perf_counter() - command.published_at)
                    moving_since = time.perf_counter() if np.any(command.value.u) else None
            elif moving_since is not None and time.perf_counter() - moving_since > hold_s:
                port.send_velocity(np.zeros(self.session.arm.n_joints))  # a late controller: hold still
                self.watchdog_stops += 1
                moving_since = None
            started = time.perf_counter()
            if started >= next_sample:
                stats.starts.append(started)
                joints = port.read_state()
                state.joints.publish(joints, joints.timestamp)
                finished = time.perf_counter()
                stats.compute.append(finished - started)
                next_sample += stats.period_s
                if finished > next_sample:
                    stats.deadline_misses += 1
                    next_sample = finished

    def _features_thread(self) -> None:
        session, loop, state = self.session, self.loop, self.state
        ticker = PeriodicTicker(self.stats["features"], self.stop, epoch=self.epoch, phase_s=FEATURE_PHASE_S)
        for started in ticker:
            frame = loop.read_frame(session.camera)
            sample = loop.feature_tick(frame, self._joints_at)
            if sample is None:
                ticker.done(started, worked=False)
                continue
            state.features.publish(sample, frame.timestamp)
            self.latency.publish.append(self.clock.now() - frame.timestamp)
            ticker.done(started)

    def _joints_at(self, t: float) -> JointState:
        """The joint state at capture time t, interpolated in the history (see joint_history.py).
        A frame newer than every sample waits briefly for the next one, so it is bracketed."""
        paired = self.history.at(t)
        if paired is not None and paired.how == "after_newest":
            latest = self.state.joints.latest()
            self.state.joints.wait_newer(latest.seq if latest else 0, 2 * self.stats["arm"].period_s)
            paired = self.history.at(t)
        if paired is None:
            raise DeviceError("realtime: no joint state to pair with a frame")
        self.pairing[paired.how] = self.pairing.get(paired.how, 0) + 1
        return paired.state

    def _estimator_thread(self) -> None:
        loop, state = self.loop, self.state
        ticker = PeriodicTicker(self.stats["estimator"], self.stop, epoch=self.epoch,
                                phase_s=self.stats["controller"].period_s / 2)
        seen = _seq(state.features)  # no increment across a re-probe
        for started in ticker:
            latest = state.features.latest()
            if latest is None or latest.seq == seen:
                ticker.done(started, worked=False)
                continue
            seen = latest.seq
            estimate = loop.estimator_tick(latest.value)
            if estimate is not None:
                state.estimate.publish(estimate, estimate.timestamp)
            ticker.done(started)

    def _controller_thread(self) -> None:
        """Algorithm 2: t0 = now; latest features and J_hat; u; send; wait T_c - elapsed."""
        loop, state = self.loop, self.state
        self._raise_priority(self.stats["controller"], CONTROLLER_PRIORITY)
        ticker = PeriodicTicker(self.stats["controller"], self.stop, spin_s=CONTROLLER_SPIN_S, epoch=self.epoch)
        seq = _seq(state.command)
        for started in ticker:
            now = self.clock.now()
            features, estimate, joints = state.features.latest(), state.estimate.latest(), state.joints.latest()
            # _start_threads starts this thread once a joint state and an estimate were published
            assert estimate is not None and joints is not None
            sample = features.value if features is not None else None
            with loop.timer.section("controller"):
                u, reason = loop.control(sample, estimate.value, joints.value, now)
            seq += 1  # the only publisher of commands: the record's seq equals the signal's
            command = state.command.publish(VelocityCommand(u, now, seq, reason), now)
            self.steps.put(ControlStep(now, sample, joints.value, u, reason, estimate.value, command.seq))
            if sample is not None:
                self.latency.feature_use.append(now - sample.features.timestamp)
            ticker.done(started)

    def _raise_priority(self, stats: ThreadStats, priority: int) -> None:
        if not self.config.schedule.os_priority:
            return
        refused, first_time = raise_to_fifo(priority), stats.os_priority == "normal"
        stats.os_priority = f"normal: {refused}" if refused else f"SCHED_FIFO {priority}"
        if refused and first_time and stats.name == "controller":  # threads restart after each re-probe
            log.warning("realtime: the controller thread runs at normal priority: %s", refused)

    # ----- report --------------------------------------------------------------------------------
    def report(self) -> dict:
        return timing_report(self, SWITCH_INTERVAL_S)


def _seq(signal) -> int:
    """The seq of a signal's latest value, 0 before the first."""
    latest = signal.latest()
    return latest.seq if latest is not None else 0
