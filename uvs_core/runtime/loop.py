"""Per-run bookkeeping shared by both schedules: the goal, the current estimate, the feature and
estimator ticks, the record of each control step, the stop test and the reasons a run ends."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np

from ..config.model import PipelineConfig
from ..context import seeded_rng
from ..errors import RunAborted
from ..jacobian import relative_error
from ..records import Frame, Increment, JacobianEstimate, JointState
from ..stages import CameraDriver
from .excitation import Excitation
from .faults import FeatureFaults
from .outlier_gate import OutlierGate
from .progress import Progress
from .record import RunRecorder
from .servo import Commander, FeatureSample, IncrementTracker
from .session import RunSession, TerminationSignals
from .task import Goal, execute_probes, go_to_start, teach_goal
from .timing import SectionTimer
from .truth import truth_row
from .video import FrameVideo

MAX_BRAKING_STEPS = 1000  # the guard ramps to zero in v_max / (a_max dt) steps; this only bounds a bug


class ServoLoop:
    def __init__(self, session: RunSession, config: PipelineConfig, recorder: RunRecorder, progress: Progress):
        self.session, self.config, self.recorder, self.progress = session, config, recorder, progress
        self.timer = SectionTimer()
        self.goal: Goal | None = None
        self.estimate: JacobianEstimate | None = None
        self.tracker: IncrementTracker | None = None
        self.commander: Commander | None = None
        self.faults = FeatureFaults(config.faults, seeded_rng(config.schedule.seed, "faults"))
        schedule = config.schedule
        self.gate = OutlierGate(schedule.outlier_gate_px, schedule.outlier_gate_motion_ratio) \
            if schedule.outlier_gate_px is not None else None
        self.t_start: float | None = None  # clock time of the first exploratory move at the start pose
        self._pending_init: list[Increment] | None = None  # probes of an (re)initialisation, for the next row
        self.steps = 0
        self._last_frame_seq: int | None = None
        self._last_image: np.ndarray | None = None  # a copy: a camera may fill the same buffer each frame
        self.frames_repeated = 0  # frames the camera handed out again (no new frame that period)
        self.below_tolerance = 0
        self.zero_since: float | None = None
        self.finished = False
        self.converged = False
        self.end_reason = ""
        self.last_row: dict = {}
        self.peak_velocity = 0.0
        self._stop_arm = session.stop_arm  # how finish() stops the arm: see stop_arm_with
        self.schedule_timing: dict | None = None  # see keep_schedule_timing
        self.error_history: list[float] = []
        self.reprobes: list[dict] = []  # when stall recovery re-probed: step and error
        self.reprobe_requested = False
        self.video = FrameVideo(recorder.run_dir / "camera.avi", 1.0 / config.schedule.feature_period_s) \
            if config.record.video else None

    @property
    def J_hat(self) -> np.ndarray:
        assert self.estimate is not None, "prepare() sets the estimate"
        return self.estimate.J

    def close(self) -> None:
        if self.video is not None:
            self.video.close()

    # ----- what a schedule sets -------------------------------------------------------------------
    def use_estimate(self, estimate: JacobianEstimate) -> None:
        """The estimate the next steps use and record (the one the controller used, in realtime)."""
        self.estimate = estimate

    def stop_arm_with(self, stop: Callable[[], None]) -> None:
        """Stop the arm on convergence with `stop` instead of the session's (the realtime
        schedule's arm port: it serialises driver calls across threads and drops later commands)."""
        self._stop_arm = stop

    def keep_schedule_timing(self, report: dict) -> None:
        """The schedule's own timing report (realtime), for summary.json."""
        self.schedule_timing = report

    def prepare(self, clock) -> None:
        """Hand every stage the run context, teach f* (and J*), go to the start, run the
        estimator's probes and initialise it."""
        session, config = self.session, self.config
        session.start_run(config.schedule.seed)
        self.goal = teach_goal(session, config.task, clock, config.schedule)
        go_to_start(session, config.task)
        self.t_start = clock.now()
        probes = self._probe_and_initialize(clock)
        excitation = config.excitation
        self.commander = Commander(
            session.controller, self.goal.f_star, session.arm.velocity_limits, session.arm.position_limits,
            config.schedule.control_period_s, config.schedule.max_feature_age_s, config.schedule.latency_compensation,
            self.goal.jacobian,
            Excitation(excitation, seeded_rng(config.schedule.seed, "excitation"))
            if excitation.amplitude > 0 else None)
        self.recorder.write_json("goal.json", {
            "f_star": self.goal.f_star, "probes": [increment_row(p) for p in probes], "J0": self.J_hat,
            "goal_jacobian": self.goal.jacobian, "goal_probes": [increment_row(p) for p in self.goal.probes],
            "goal_probe_time_s": self.goal.probe_time_s,
            "truth": truth_row(self.goal.truth, None) if self.goal.truth else None})
        self.progress.start()

    def _probe_and_initialize(self, clock) -> list[Increment]:
        session = self.session
        assert self.goal is not None, "prepare() teaches the goal first"
        m, n = self.goal.f_star.size, session.arm.n_joints
        probes = execute_probes(session, clock, session.estimator.probe_moves(n), self.config.schedule)
        self.estimate = dataclasses.replace(session.estimator.initialize(m, n, probes), seq=0)
        self.tracker = IncrementTracker(session.estimator)
        self._pending_init = probes
        if self.gate is not None:
            self.gate.reset()
        return probes

    # ----- the ticks both schedules run ----------------------------------------------------------
    def read_frame(self, camera: CameraDriver) -> Frame:
        with self.timer.section("render"):
            return camera.read()

    def feature_tick(self, frame: Frame, joints_at: Callable[[float], JointState]) -> FeatureSample | None:
        """Feature tick: the frame's features (with any injected faults), paired with
        joints_at(its capture time); None for a frame already measured (a camera with no new
        frame this period hands out its last one again), so the last sample stays paired with
        its own capture-time joints instead of an old image with a new joint state."""
        repeat = frame.seq == self._last_frame_seq
        self._last_frame_seq = frame.seq
        self.frames_repeated += int(repeat)
        if repeat:
            return None
        joints = joints_at(frame.timestamp)
        if self.video is not None:
            self.video.write(frame.image, frame.timestamp)
        if self.recorder.observer is not None:
            self.recorder.observer.frame(frame)
        with self.timer.section("features"):
            features = self.session.features.extract(frame)
        if self.faults.active:
            features = self.faults.apply(features)
        same_image = self._last_image is not None and np.array_equal(frame.image, self._last_image)
        self._last_image = frame.image.copy()
        sample = FeatureSample(features, joints, same_image)
        return self.gate.check(sample, self.estimate) if self.gate is not None else sample

    def control(self, sample: FeatureSample | None, estimate: JacobianEstimate, joints: JointState,
                now: float) -> tuple[np.ndarray, str | None]:
        """Controller tick: the command to send, within the safety limits, and why it is zero
        when it is a stop for safety (sent at once, not ramped: see safety.py)."""
        commander, guard = self.commander, self.session.guard
        assert commander is not None and guard is not None, "prepare() and connecting the arm create them"
        u, reason = commander.command(sample, estimate, joints, now)
        if reason is not None:
            guard.stopped()
            return u, reason
        return guard.limit(u, joints.q), None

    def estimator_tick(self, sample: FeatureSample | None) -> JacobianEstimate | None:
        """Estimator tick: the new estimate from the latest sample, or None when there was none."""
        assert self.tracker is not None, "prepare() creates the tracker"
        with self.timer.section("estimator"):
            return self.tracker.offer(sample)

    def reprobe(self, clock) -> None:
        """Stall recovery: the estimate has gone wrong along the error direction (the error sits
        near the left null space of J_hat, so u ~ 0 and the arm stops teaching the estimator
        anything). Re-running the exploratory moves here gives a fresh local estimate."""
        self.reprobe_requested = False
        self.reprobes.append({"step": self.steps, "error_px": self.error_history[-1]})
        self.error_history.clear()
        self._brake(clock)
        try:
            self._probe_and_initialize(clock)
        except ValueError as exc:  # the probes could not excite every joint here: keep the estimate
            self.reprobes[-1]["skipped"] = str(exc)
            assert self.tracker is not None, "prepare() creates the tracker"
            self.tracker.break_chain()  # but not the last sample: the arm moved since
            if self.gate is not None:
                self.gate.reset()

    def _brake(self, clock) -> None:
        """Come to rest within the acceleration limit (a re-probe is no emergency), then stop."""
        session, guard = self.session, self.session.guard
        assert guard is not None, "connecting the arm creates the guard"
        for _ in range(MAX_BRAKING_STEPS):
            if not np.any(guard.previous):
                break
            session.send_velocity(np.zeros(session.arm.n_joints))
            clock.wait(self.config.schedule.control_period_s)
        session.stop()

    def _stalled(self, error: float) -> bool:
        schedule = self.config.schedule
        window = max(1, round(schedule.stall_window_s / schedule.control_period_s))
        self.error_history.append(error)
        return (schedule.reprobe_on_stall and len(self.reprobes) < schedule.max_reprobes
                and len(self.error_history) > window and error > schedule.stall_ratio * self.error_history[-window - 1]
                and bool(self.session.estimator.probe_moves(self.session.arm.n_joints)))

    # ----- recording and judging ------------------------------------------------------------------
    def after_control(self, now: float, sample: FeatureSample | None, joints, sent: np.ndarray,
                      reason: str | None) -> None:
        """Record the step just commanded (with self.estimate, the estimate it used); decide
        whether the run is over."""
        task, estimate, goal, tracker = self.config.task, self.estimate, self.goal, self.tracker
        assert estimate is not None and goal is not None and tracker is not None, "prepare() runs first"
        self.peak_velocity = max(self.peak_velocity, float(np.max(np.abs(sent))))
        f = sample.features.f if sample is not None else np.full_like(goal.f_star, np.nan)
        measured = reason is None or sample is not None
        error = self.session.controller.error_norm(f, goal.f_star) if measured else float("nan")
        row = {"step": self.steps + 1, "t": now, "q": joints.q, "q_dot": joints.q_dot, "u": sent, "f": f,
               "f_star": goal.f_star, "error_px": error,
               "valid": None if sample is None else sample.features.valid,
               "feature_age_s": None if sample is None else now - sample.features.timestamp,
               "J_hat": estimate.J, "J_hat_seq": estimate.seq, "cond_J_hat": float(np.linalg.cond(estimate.J)),
               "J_std": (None if estimate.covariance is None
                         else np.sqrt(np.diagonal(estimate.covariance, axis1=1, axis2=2))),
               "estimator_info": estimate.info, "zero_reason": reason}
        if self._pending_init is not None:
            row["estimator_init"] = {"probes": [increment_row(p) for p in self._pending_init]}
            self._pending_init = None
        row["increments"] = [increment_row(i) for i in tracker.take_fed()]
        truth = self.session.truth
        if truth is not None:
            with self.timer.section("truth"):
                row["truth"] = truth_row(truth.ground_truth(), goal.truth)
                row["truth"]["J_hat_error"] = relative_error(estimate.J, row["truth"]["J"])
        with TerminationSignals.deferred():  # a stop signal now would leave a row written but not counted
            self.recorder.step(row)
            self.steps = row["step"]
        self.last_row = row
        self.progress.update(self.steps, now, error, row.get("truth", {}).get("error_px"), reason)
        self._check_workspace(row)
        self._judge(now, error, reason, task)

    def _check_workspace(self, row: dict) -> None:
        workspace = self.config.safety.workspace
        if workspace is None or "truth" not in row:
            return
        position = np.asarray(row["truth"]["cam2world"])[:3, 3]
        if np.any(position < workspace.min_xyz) or np.any(position > workspace.max_xyz):
            raise RunAborted(f"stopped at step {self.steps}: the camera at {np.round(position, 3).tolist()} m left "
                             f"safety.workspace (min {list(workspace.min_xyz)}, max {list(workspace.max_xyz)})")

    def _judge(self, now: float, error: float, reason: str | None, task) -> None:
        limit_s = self.config.safety.max_run_time_s
        if limit_s is not None and self.t_start is not None and now - self.t_start > limit_s:
            self.finish(False, f"run time limit: {limit_s} s since the start pose (safety.max_run_time_s), "
                        f"error {error:.3f} px")
            return
        if reason is not None:
            self.zero_since = now if self.zero_since is None else self.zero_since
            timeout = self.config.schedule.feature_loss_timeout_s
            if now - self.zero_since > timeout and self.steps > 1:
                raise RunAborted(f"stopped at step {self.steps}: {reason}, for longer than "
                                 f"schedule.feature_loss_timeout_s ({timeout} s)")
            return
        self.zero_since = None
        self.below_tolerance = self.below_tolerance + 1 if error < task.tolerance_px else 0
        if self.below_tolerance >= task.hold_steps:
            self.finish(True, f"||f* - f|| = {error:.4f} px < {task.tolerance_px} px for {task.hold_steps} steps")
        elif self.steps >= task.max_steps:
            self.finish(False, f"not converged after {task.max_steps} steps (error {error:.3f} px)")
        elif self.below_tolerance == 0 and self._stalled(error):
            self.reprobe_requested = True

    def finish(self, converged: bool, reason: str) -> None:
        self.finished, self.converged, self.end_reason = True, converged, reason
        self._stop_arm()


def increment_row(increment: Increment) -> dict:
    """An Increment as the record keeps it (see docs/record-format.md)."""
    return {"q0": increment.q0, "q1": increment.q1, "f0": increment.f0, "f1": increment.f1,
            "t0": increment.t0, "t1": increment.t1, "after_gap": increment.after_gap}
