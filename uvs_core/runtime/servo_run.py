"""One run's control step as values, through parts that each own one concern:

    Frame ──sampler──► FeatureSample ──feed──► JacobianEstimate
          ──commander + guard──► GuardedCommand ──commands──► the arm
          ──steps──► a row of steps.jsonl ──judge──► Verdict

A schedule (lockstep.py, realtime/) decides when each part runs and on which thread, passes the
values between them, and acts on the verdict: go on, end the run (`end`), re-probe
(`reprobe`), or unwind a joint blocked at its limit (`unwind`, unwind.py). The parts never
reach into each other.
"""

from __future__ import annotations

import numpy as np

from ..config.model import PipelineConfig
from ..context import seeded_rng
from ..errors import ExitCode
from ..faults.camera import injected_counts
from ..records import Frame, JacobianEstimate, JointState
from ..stages import CameraDriver
from .commands import GuardedCommand
from .estimator_feed import EstimatorFeed
from .excitation import Excitation
from .limit_block import limit_note
from .progress import Progress
from .recorder import RunRecorder
from .sampler import FeatureSampler
from .servo import Commander, FeatureSample
from .session import RunSession
from .stats import RunStats
from .step_rows import StepRecorder, increment_row
from .task import Goal, go_to_start, teach_goal
from .timing import SectionTimer
from .truth import truth_row
from .unwind import turn_joint
from .verdict import CONTINUE, Judge, Verdict
from .video import FrameVideo

MAX_BRAKING_STEPS = 1000  # the guard ramps to zero in v_max / (a_max dt) steps; this only bounds a bug


class ServoRun:
    """The parts of one run. `prepare` teaches the goal, goes to the start and initialises the
    estimate; the parts that depend on the goal (commander, steps, judge) exist from then on."""

    def __init__(self, session: RunSession, config: PipelineConfig, recorder: RunRecorder, progress: Progress):
        self.session, self.config, self._recorder, self._progress = session, config, recorder, progress
        self.timer = SectionTimer()
        self._video = FrameVideo(recorder.run_dir / "camera.avi", 1.0 / config.schedule.feature_period_s) \
            if config.record.video else None
        self.sampler = FeatureSampler(session.features, config, self.timer, self._video, recorder.observer)
        self.feed = EstimatorFeed(session.estimator, self.timer)
        self.commands = session.commands
        self._goal: Goal | None = None
        self._commander: Commander | None = None
        self._steps: StepRecorder | None = None
        self._judge: Judge | None = None
        self._verdict: Verdict | None = None
        self._schedule_timing: dict | None = None

    # ----- before servoing ----------------------------------------------------------------------------
    def prepare(self, clock) -> JacobianEstimate:
        """Hand every stage the run context, teach f* (and J*), go to the start, run the
        estimator's probes; return J0."""
        session, config = self.session, self.config
        self.commands.stamp_with(clock.now)
        session.start_run(config.schedule.seed)
        goal = self._goal = teach_goal(session, self.sampler, config.task, clock, config.schedule)
        go_to_start(session, config.task)
        t_start = clock.now()
        estimate, probes = self.feed.initialize(session, self.sampler, clock, goal.f_star.size, config.schedule)
        excitation = config.excitation
        self._commander = Commander(
            session.controller, goal.f_star, session.arm.velocity_limits, session.arm.position_limits,
            config.schedule.control_period_s, config.schedule.max_feature_age_s, config.schedule.latency_compensation,
            goal.jacobian,
            Excitation(excitation, seeded_rng(config.schedule.seed, "excitation"))
            if excitation.amplitude > 0 else None, config.task.path, goal.image_size)
        self._steps = StepRecorder(self._recorder, self._progress, session.controller, goal, session.truth, self.timer)
        self._judge = Judge(config, t_start, bool(session.estimator.probe_moves(session.arm.n_joints)),
                            self.commands.guard.hard_limits)
        self._recorder.write_json("goal.json", {
            "f_star": goal.f_star, "probes": [increment_row(p) for p in probes], "J0": estimate.J,
            "goal_jacobian": goal.jacobian, "goal_probes": [increment_row(p) for p in goal.probes],
            "goal_probe_time_s": goal.probe_time_s,
            "truth": truth_row(goal.truth, None) if goal.truth else None})
        self._progress.start()
        return estimate

    # ----- the control step -------------------------------------------------------------------------
    def read_frame(self, camera: CameraDriver) -> Frame:
        with self.timer.section("render"):
            return camera.read()

    def command(self, sample: FeatureSample | None, estimate: JacobianEstimate, joints: JointState,
                now: float) -> GuardedCommand:
        """The law's command within the safety limits, or a zero for safety with its reason."""
        commander = self._commander
        assert commander is not None, "prepare() creates the commander"
        u, reason = commander.command(sample, estimate, joints, now)
        if reason is not None:
            return self.commands.safety_zero(reason)
        return self.commands.limit(u, joints.q)

    def end_step(self, now: float, sample: FeatureSample | None, joints: JointState, sent: np.ndarray,
                 zero_reason: str | None, estimate: JacobianEstimate, limited: tuple[int, ...] = ()) -> Verdict:
        """Record the step commanded at `now` (`sent`, computed with `estimate`; `limited`: the
        joints the guard held back by their position bound) and judge it."""
        steps, judge = self._steps, self._judge
        assert steps is not None and judge is not None, "prepare() runs first"
        self._recorder.commands(self.commands.take_received())
        self._progress.note_limits(limit_note(limited, joints.q, self.commands.guard.hard_limits))
        recorded = steps.record(now, sample, joints, sent, zero_reason, estimate, *self.feed.take_for_record())
        return judge.judge(recorded.step, now, recorded.error_px, zero_reason, recorded.truth, limited, joints.q,
                           sent, joints.q_dot)

    def end(self, verdict: Verdict) -> None:
        """The run is over: halt the arm (later commands are dropped) and keep the verdict."""
        self._verdict = verdict
        self.commands.halt()

    @property
    def verdict(self) -> Verdict | None:
        """The verdict that ended the run (None while it runs, or when an error ended it)."""
        return self._verdict

    # ----- stall recovery ---------------------------------------------------------------------------
    def reprobe(self, clock) -> JacobianEstimate | None:
        """The estimate has gone wrong along the error direction (the error sits near the left
        null space of J_hat, so u ~ 0 and the arm stops teaching the estimator anything):
        brake, re-run the exploratory moves, return the fresh local estimate, or None (keep the
        estimate) when the probes could not excite every joint here."""
        judge, goal = self._judge, self._goal
        assert judge is not None and goal is not None, "prepare() runs first"
        judge.reprobe_started()
        reprobe = judge.reprobes[-1]
        self._progress.event(f"re-probe {len(judge.reprobes)} at step {reprobe['step']}: the error stalled at "
                             f"{reprobe['error_px']:.3f} px; braking and probing again")
        self._brake(clock)
        self.sampler.restart()
        try:
            estimate, _ = self.feed.initialize(self.session, self.sampler, clock, goal.f_star.size,
                                               self.config.schedule)
            return estimate
        except ValueError as exc:
            judge.reprobe_skipped(str(exc))
            self.feed.break_chain()  # but not the last sample: the arm moved since
            return None

    # ----- a joint blocked at its limit --------------------------------------------------------------
    def unwind(self, clock, verdict: Verdict) -> Verdict:
        """Turn the blocked joint by verdict.turn_rad (2 pi: the same pose) with the features held:
        no estimator update, the goal and J_hat unchanged. CONTINUE once it is turned and every
        point is seen again; a failed verdict (exit 3) when the points do not come back."""
        judge, blocked = self._judge, verdict.blocked
        assert judge is not None and blocked is not None, "the judge's unwind verdict names the joint"
        self._brake(clock)
        outcome = turn_joint(self.commands, self.session, self.sampler, clock, self.config, blocked.joint,
                             verdict.turn_rad)
        self.commands.stop()
        self.sampler.restart()
        self.feed.break_chain()  # no increment spans the turn: q moved 2 pi, the image did not
        judge.unwind_ended(outcome.as_dict())
        if outcome.lost_at_end is not None:
            return Verdict.failed(f"after unwinding joint {blocked.joint + 1}: {outcome.lost_at_end}",
                                  ExitCode.ABORTED)
        return CONTINUE

    def _brake(self, clock) -> None:
        """Come to rest within the acceleration limit (a re-probe is no emergency), then stop."""
        commands = self.commands
        for _ in range(MAX_BRAKING_STEPS):
            if commands.at_rest:
                break
            commands.send_at_present(np.zeros(self.session.arm.n_joints), "brake")
            clock.wait(self.config.schedule.control_period_s)
        commands.stop()

    # ----- after the run ----------------------------------------------------------------------------
    def report_schedule_timing(self, report: dict) -> None:
        """The schedule's own timing report (realtime), for summary.json."""
        self._schedule_timing = report

    def stats(self) -> RunStats:
        steps, judge, goal, verdict, commands = self._steps, self._judge, self._goal, self._verdict, self.commands
        return RunStats(
            converged=verdict is not None and verdict.converged,
            end_reason=verdict.reason if verdict is not None else "",
            steps=steps.steps if steps is not None else 0,
            last_row=steps.last_row if steps is not None else {},
            start_time_s=judge.t_start if judge is not None else None,
            goal_probe_time_s=goal.probe_time_s if goal is not None else None,
            faults_injected=self.sampler.faults.injected,
            frames_repeated=self.sampler.frames_repeated,
            samples_unchanged=self.feed.samples_unchanged,
            camera_faults_injected=injected_counts(self.session.camera),
            outliers_gated=self.sampler.outliers_gated,
            peak_joint_velocity_rad_s=steps.peak_velocity if steps is not None else 0.0,
            commands_limited=commands.guard.counts.as_dict(),
            command_path=commands.counts.as_dict(),
            safety_limits=commands.guard.limits(),
            reprobes=judge.reprobes if judge is not None else [],
            blocked_by_limit=judge.blocked if judge is not None else [],
            timing=self.timer.summary_ms(),
            schedule_timing=self._schedule_timing,
            stop_failures=self.session.stop_failures,
            tracking=judge.tracking.result() if judge is not None and judge.tracking is not None else None)

    def close(self) -> None:
        """After the arm's last stop: the commands not yet recorded go to commands.jsonl."""
        try:
            self._recorder.commands(self.commands.take_received())
        finally:
            if self._video is not None:
                self._video.close()
