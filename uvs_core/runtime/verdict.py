"""After each recorded control step, the judge's verdict: go on, converged, failed (with the reason
and the exit status), re-probe, or unwind a joint. Schedules act on the verdict; the judge only decides.

In order, for a step at time `now` with error `error` px (NaN when unmeasured) and `zero_reason`
(why the command was a zero for safety, or None):
  1. the camera left safety.workspace (simulation, from the step's ground truth): failed, exit 3;
  2. safety.max_run_time_s passed since the start pose: failed, exit 1;
  3. a zero for safety for longer than schedule.feature_loss_timeout_s: failed, exit 3;
  4. the error below task.tolerance_px for task.hold_steps steps in a row: converged;
  5. task.max_steps steps: failed, exit 1;
  6. blocked by a joint at its limit for task.limits.blocked_after_s (limit_block.py): unwind it
     (task.limits.unwind, a joint it can help), else failed, exit 3, naming the joint;
  7. the error not down by schedule.stall_ratio over schedule.stall_window_s (stall recovery on,
     re-probes left, an estimator that probes): re-probe.
A tracking task (task.track) replaces 4-6: each step is scored (tracking_score.py) and the run
ends after task.track.duration_s: converged when the error settled, else failed, exit 1.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..config.model import PipelineConfig
from ..errors import ExitCode
from .limit_block import BlockDetector, Blocked, unwind_turn
from .tracking_score import TrackingScorer


@dataclass(frozen=True)
class Verdict:
    kind: str  # "continue", "converged", "failed", "reprobe" or "unwind"
    reason: str = ""
    exit_code: int = ExitCode.OK
    blocked: Blocked | None = None  # unwind: the joint to turn
    turn_rad: float = 0.0  # unwind: by how much (+-2 pi)

    @property
    def ends_run(self) -> bool:
        return self.kind in ("converged", "failed")

    @property
    def converged(self) -> bool:
        return self.kind == "converged"

    @property
    def reprobe(self) -> bool:
        return self.kind == "reprobe"

    @property
    def unwind(self) -> bool:
        return self.kind == "unwind"

    @classmethod
    def failed(cls, reason: str, exit_code: int) -> "Verdict":
        return cls("failed", reason, exit_code)


CONTINUE = Verdict("continue")
REPROBE = Verdict("reprobe")


class Judge:
    def __init__(self, config: PipelineConfig, t_start: float, can_probe: bool,
                 position_limits: np.ndarray | None = None):
        self.task, self.schedule, self.safety = config.task, config.schedule, config.safety
        self.t_start = t_start  # clock time of the first exploratory move at the start pose
        self.can_probe = can_probe  # the estimator has exploratory moves to re-run
        self.reprobes: list[dict] = []  # when stall recovery re-probed: step and error (and why it was skipped)
        self._below_tolerance = 0
        self._zero_since: float | None = None
        self._errors: list[float] = []  # since the start or the last re-probe, for the stall test
        self._step = 0
        self.tracking = TrackingScorer(self.task.track) if self.task.track is not None else None
        self.hard_limits = position_limits  # (n, 2) rad: without them no joint is judged blocked
        window_s = config.task.limits.blocked_after_s if position_limits is not None else None
        self._blocks = BlockDetector(window_s, config.schedule.stall_ratio, position_limits) \
            if window_s is not None and position_limits is not None else None
        self.blocked: list[dict] = []  # each time a joint at its limit blocked the run, and what was done
        self._unwound: set[int] = set()

    def judge(self, step: int, now: float, error: float, zero_reason: str | None,
              truth: dict | None = None, limited: tuple[int, ...] = (), q: np.ndarray | None = None,
              u: np.ndarray | None = None, q_dot: np.ndarray | None = None) -> Verdict:
        """`limited`: the joints the guard held back by their position bound this step, at `q` (n,) rad;
        `u`, `q_dot`: the command sent and the measured joint speeds (a tracking task scores their use)."""
        self._step = step
        left = self._left_workspace(step, truth)
        if left is not None:
            return Verdict.failed(left, ExitCode.ABORTED)
        limit_s = self.safety.max_run_time_s
        if limit_s is not None and now - self.t_start > limit_s:
            return Verdict.failed(f"run time limit: {limit_s} s since the start pose (safety.max_run_time_s), "
                                  f"error {error:.3f} px", ExitCode.NOT_CONVERGED)
        if self.tracking is not None:
            ended = self._tracked(now, error, zero_reason, truth, u, q_dot)
            if ended is not None:
                return ended
        if zero_reason is not None:
            self._zero_since = now if self._zero_since is None else self._zero_since
            timeout = self.schedule.feature_loss_timeout_s
            if now - self._zero_since > timeout and step > 1:
                return Verdict.failed(f"stopped at step {step}: {zero_reason}, for longer than "
                                      f"schedule.feature_loss_timeout_s ({timeout} s)", ExitCode.ABORTED)
            return CONTINUE
        self._zero_since = None
        if self.tracking is not None:
            return CONTINUE
        task = self.task
        self._below_tolerance = self._below_tolerance + 1 if error < task.tolerance_px else 0
        if self._below_tolerance >= task.hold_steps:
            return Verdict("converged", f"||f* - f|| = {error:.4f} px < {task.tolerance_px} px for "
                                        f"{task.hold_steps} steps")
        if step >= task.max_steps:
            return Verdict.failed(f"not converged after {task.max_steps} steps (error {error:.3f} px)",
                                  ExitCode.NOT_CONVERGED)
        blocked = self._blocks.update(now, error, limited, q) if self._blocks is not None else None
        if blocked is not None:
            return self._at_limit(step, blocked)
        if self._below_tolerance == 0 and self._stalled(error):
            return REPROBE
        return CONTINUE

    def _tracked(self, now: float, error: float, zero_reason: str | None, truth: dict | None,
                 u: np.ndarray | None, q_dot: np.ndarray | None) -> Verdict | None:
        """Score a tracking step; the verdict that ends the run once task.track.duration_s passed."""
        scorer, track = self.tracking, self.task.track
        assert scorer is not None and track is not None
        # a zero for safety: its error is of features that can no longer be trusted; NaN scores it lost
        scorer.add(now, error if zero_reason is None else float("nan"), (truth or {}).get("error_px"), u=u,
                   q_dot=q_dot)
        if scorer.elapsed(now) < track.duration_s:
            return None
        score = scorer.result()
        if not score["settled"]:
            return Verdict.failed(f"tracking: never settled below {track.settle_px} px for {track.settle_hold_s} s "
                                  f"in {track.duration_s} s (error {error:.3f} px)", ExitCode.NOT_CONVERGED)
        rms = score["rms_error_px"]
        return Verdict("converged", f"tracking: {track.duration_s} s, settled after {score['time_to_settle_s']:.2f} s, "
                                    f"RMS {'-' if rms is None else f'{rms:.3f}'} px after, "
                                    f"{score['lost_track_events']} lost-track events")

    def _left_workspace(self, step: int, truth: dict | None) -> str | None:
        workspace = self.safety.workspace
        if workspace is None or truth is None:
            return None
        position = np.asarray(truth["cam2world"])[:3, 3]
        if np.any(position < workspace.min_xyz) or np.any(position > workspace.max_xyz):
            return (f"stopped at step {step}: the camera at {np.round(position, 3).tolist()} m left "
                    f"safety.workspace (min {list(workspace.min_xyz)}, max {list(workspace.max_xyz)})")
        return None

    def _stalled(self, error: float) -> bool:
        schedule = self.schedule
        window = max(1, round(schedule.stall_window_s / schedule.control_period_s))
        self._errors.append(error)
        return (schedule.reprobe_on_stall and len(self.reprobes) < schedule.max_reprobes
                and len(self._errors) > window and error > schedule.stall_ratio * self._errors[-window - 1]
                and self.can_probe)

    def _at_limit(self, step: int, blocked: Blocked) -> Verdict:
        """Unwind the blocking joint where that can help, else end the run naming it."""
        limits = self.task.limits
        assert self.hard_limits is not None, "a joint is judged blocked only against its limits"
        turn, why_not = unwind_turn(blocked, self.hard_limits, self.safety.position_margin_rad) \
            if limits.unwind else (None, "task.limits.unwind is off")
        if turn is not None and blocked.joint in self._unwound:
            turn, why_not = None, "it was unwound before and is blocked again"
        if turn is not None and len(self._unwound) >= limits.max_unwinds:
            turn, why_not = None, f"task.limits.max_unwinds ({limits.max_unwinds}) are spent"
        event = {"step": step, **blocked.as_dict()}
        self.blocked.append(event)
        held = (f"held there {blocked.held_s:.1f} s while the error stayed at {blocked.error_px:.3f} px")
        if turn is None:
            event["action"] = f"ended: {why_not}"
            return Verdict.failed(f"blocked at step {step} by {blocked.describe()} ({held}); unwinding cannot "
                                  f"help: {why_not}", ExitCode.ABORTED)
        event["action"] = f"unwind by {turn:+.4f} rad"
        self._unwound.add(blocked.joint)
        self.unwind_ended({})  # steps a realtime controller computed before it paused judge afresh
        return Verdict("unwind", f"blocked at step {step} by {blocked.describe()} ({held}): unwinding it by "
                                 f"{turn:+.3f} rad", blocked=blocked, turn_rad=turn)

    def unwind_ended(self, outcome: dict) -> None:
        """The unwind is over: how it went (for the summary), and the tests start afresh."""
        self.blocked[-1].update(outcome)
        if self._blocks is not None:
            self._blocks.clear()
        self._errors.clear()
        self._zero_since = None  # the pause is no time of lost features

    def reprobe_started(self) -> None:
        """A re-probe begins: note it, and judge the stall afresh after it."""
        self.reprobes.append({"step": self._step, "error_px": self._errors[-1]})
        self._errors.clear()
        self._zero_since = None  # the pause is no time of lost features

    def reprobe_skipped(self, why: str) -> None:
        """The re-probe could not excite every joint: the estimate was kept."""
        self.reprobes[-1]["skipped"] = why
