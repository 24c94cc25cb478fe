"""The judge on its own, one verdict each: go on, converged after exactly hold_steps steps below
tolerance, failed at the step limit and at the run time limit (exit 1), failed when a zero for
safety lasts past the feature-loss timeout and when the camera leaves the workspace (exit 3),
re-probe when the error stalls; and what a re-probe leaves in the summary."""

from types import SimpleNamespace

import numpy as np
import pytest

from uvs_core.config.model import SafetyConfig, ScheduleConfig, TaskConfig, Workspace
from uvs_core.errors import ExitCode
from uvs_core.runtime.limit_block import Blocked
from uvs_core.runtime.verdict import CONTINUE, REPROBE, Judge, Verdict

DT = 0.02


def judge(task=None, schedule=None, safety=None, t_start=0.0, can_probe=True) -> Judge:
    task = TaskConfig(desired={"features": [0.0] * 8}, **(task or {}))
    schedule = ScheduleConfig(control_period_s=DT, **(schedule or {}))
    config = SimpleNamespace(task=task, schedule=schedule, safety=SafetyConfig(**(safety or {})))
    return Judge(config, t_start, can_probe)  # type: ignore[arg-type]


def run(j: Judge, errors, zero_reasons=None, t0=0.0, truths=None) -> list[Verdict]:
    verdicts = []
    for k, error in enumerate(errors):
        reason = zero_reasons[k] if zero_reasons is not None else None
        truth = truths[k] if truths is not None else None
        verdicts.append(j.judge(k + 1, t0 + k * DT, error, reason, truth))
        if verdicts[-1].ends_run:
            break
    return verdicts


def test_an_error_above_tolerance_goes_on():
    assert run(judge(), [5.0, 4.0, 3.0]) == [CONTINUE] * 3


def test_converged_after_exactly_hold_steps_steps_below_tolerance_in_a_row():
    verdicts = run(judge(task={"hold_steps": 3, "tolerance_px": 0.1}), [0.05, 0.05, 0.2, 0.05, 0.05, 0.09])
    assert [v.kind for v in verdicts] == ["continue"] * 5 + ["converged"]
    last = verdicts[-1]
    assert last.converged and last.ends_run and last.exit_code == ExitCode.OK
    assert last.reason == "||f* - f|| = 0.0900 px < 0.1 px for 3 steps"


def test_failed_not_converged_at_the_step_limit():
    verdicts = run(judge(task={"max_steps": 4}), [5.0] * 10)
    assert len(verdicts) == 4 and verdicts[-1] == Verdict.failed("not converged after 4 steps (error 5.000 px)",
                                                                 ExitCode.NOT_CONVERGED)
    assert not verdicts[-1].converged and verdicts[-1].ends_run


def test_failed_at_the_run_time_limit_counted_from_the_start_pose():
    j = judge(safety={"max_run_time_s": 0.05}, t_start=1.0)
    verdicts = run(j, [5.0] * 10, t0=1.0)
    assert len(verdicts) == 4  # t = 1.06 is the first step past 1.0 + 0.05
    assert verdicts[-1].exit_code == ExitCode.NOT_CONVERGED
    assert verdicts[-1].reason == "run time limit: 0.05 s since the start pose (safety.max_run_time_s), error 5.000 px"


def test_failed_aborted_when_a_zero_for_safety_lasts_past_the_feature_loss_timeout():
    reasons = [None, "features lost: dot 2 hidden", "features lost: dot 2 hidden", "features lost: dot 2 hidden"]
    verdicts = run(judge(schedule={"feature_loss_timeout_s": 0.03}), [5.0, np.nan, np.nan, np.nan], reasons)
    assert [v.kind for v in verdicts] == ["continue", "continue", "continue", "failed"]
    assert verdicts[-1].exit_code == ExitCode.ABORTED
    assert verdicts[-1].reason == ("stopped at step 4: features lost: dot 2 hidden, for longer than "
                                   "schedule.feature_loss_timeout_s (0.03 s)")


def test_a_measured_step_between_lost_ones_restarts_the_feature_loss_clock():
    reasons = ["lost", "lost", None, "lost", "lost"]
    verdicts = run(judge(schedule={"feature_loss_timeout_s": 0.03}), [np.nan, np.nan, 5.0, np.nan, np.nan], reasons)
    assert [v.kind for v in verdicts] == ["continue"] * 5


def test_failed_aborted_when_the_camera_leaves_the_workspace():
    box = {"workspace": Workspace(min_xyz=(-1, -1, 0), max_xyz=(1, 1, 1))}
    inside, outside = np.eye(4), np.eye(4)
    outside[:3, 3] = [0.0, 0.0, 1.5]
    verdicts = run(judge(safety=box), [5.0, 5.0], truths=[{"cam2world": inside}, {"cam2world": outside}])
    assert verdicts[0] == CONTINUE and verdicts[1].exit_code == ExitCode.ABORTED
    assert verdicts[1].reason == ("stopped at step 2: the camera at [0.0, 0.0, 1.5] m left safety.workspace "
                                  "(min [-1.0, -1.0, 0.0], max [1.0, 1.0, 1.0])")


@pytest.mark.parametrize("can_probe, reprobe_on_stall, expected", [(True, True, "reprobe"), (False, True, "continue"),
                                                                   (True, False, "continue")])
def test_reprobe_when_the_error_stalls_and_a_reprobe_can_help(can_probe, reprobe_on_stall, expected):
    j = judge(schedule={"stall_window_s": 2 * DT, "stall_ratio": 0.5, "reprobe_on_stall": reprobe_on_stall},
              can_probe=can_probe)
    verdicts = run(j, [10.0, 8.0, 7.0])  # 7 > 0.5 * 10 two steps back
    assert [v.kind for v in verdicts] == ["continue", "continue", expected]
    assert verdicts[-1].reprobe == (expected == "reprobe") and not verdicts[-1].ends_run


def test_a_reprobe_is_noted_judged_afresh_and_at_most_max_reprobes():
    j = judge(schedule={"stall_window_s": DT, "stall_ratio": 0.9, "max_reprobes": 1})
    assert run(j, [10.0, 10.0])[-1] == REPROBE
    j.reprobe_started()
    j.reprobe_skipped("the probes did not excite joint 3")
    assert j.reprobes == [{"step": 2, "error_px": 10.0, "skipped": "the probes did not excite joint 3"}]
    assert run(j, [10.0, 10.0, 10.0]) == [CONTINUE] * 3  # the one re-probe allowed is spent


def test_a_pause_is_no_time_of_lost_features():
    """Steps recorded as zeros while the threads paused for a re-probe must not count toward the
    feature-loss timeout of the steps after it."""
    j = judge(schedule={"feature_loss_timeout_s": 0.03, "stall_window_s": DT, "stall_ratio": 0.9})
    assert run(j, [10.0, 10.0])[-1] == REPROBE
    assert j.judge(3, 0.04, float("nan"), "not sent: paused to re-probe") == CONTINUE
    j.reprobe_started()
    assert j.judge(4, 5.0, float("nan"), "no features yet") == CONTINUE  # 5 s later: the pause does not count


# ----- a joint at its limit ------------------------------------------------------------------------
TWO_PI = 2 * np.pi
LOW = -2.0
WIDE = [LOW, LOW + 2 * TWO_PI]  # a 4 pi range: a turn by 2 pi fits
NARROW = [LOW, LOW + TWO_PI + 0.1]  # a turn by 2 pi fits from the limit, not from 0.09 rad above it
LIMITS = np.array([[-3.0, 3.0]] * 3 + [NARROW, WIDE, WIDE])  # joints 1-3 cannot be unwound


def limit_judge(limits=None, window_s=0.1) -> Judge:
    task = TaskConfig(desired={"features": [0.0] * 8}, limits={"blocked_after_s": window_s, **(limits or {})})
    schedule = ScheduleConfig(control_period_s=DT, reprobe_on_stall=False)
    config = SimpleNamespace(task=task, schedule=schedule, safety=SafetyConfig())
    return Judge(config, 0.0, True, position_limits=LIMITS)  # type: ignore[arg-type]


def hold(j: Judge, joint: int, position: float, steps: int = 10, first_step: int = 1, t0: float = 0.0,
         error: float = 5.0) -> list[Verdict]:
    """Judge `steps` steps with `joint` held at `position` while the error stands still."""
    q = np.zeros(6)
    q[joint] = position
    verdicts = []
    for k in range(steps):
        verdicts.append(j.judge(first_step + k, t0 + k * DT, error, None, limited=(joint,), q=q))
        if verdicts[-1].kind != "continue":
            break
    return verdicts


def test_a_blocked_joint_that_cannot_be_unwound_ends_the_run_naming_it_and_why():
    j = limit_judge({"unwind": False, "max_unwinds": 0})
    verdict = hold(j, 5, LOW + 0.01)[-1]
    assert verdict == Verdict.failed(
        "blocked at step 6 by joint 6 (q[5]) at its lower limit: q = -1.990 rad, limit -2.000 rad (held there 0.1 s "
        "while the error stayed at 5.000 px); unwinding cannot help: task.limits.unwind is off", ExitCode.ABORTED)
    assert j.blocked == [{"step": 6, "joint": 5, "position_rad": LOW + 0.01, "limit_rad": LOW, "side": "lower",
                          "error_px": 5.0, "held_s": pytest.approx(0.1), "action": "ended: task.limits.unwind is off"}]


def test_a_blocked_joint_with_room_is_unwound_away_from_its_limit_then_judged_afresh():
    j = limit_judge({"unwind": True})
    verdict = hold(j, 5, LOW + 0.01)[-1]
    assert verdict.unwind and not verdict.ends_run
    assert verdict.turn_rad == TWO_PI and verdict.blocked is not None and verdict.blocked.joint == 5
    assert verdict.reason == ("blocked at step 6 by joint 6 (q[5]) at its lower limit: q = -1.990 rad, limit -2.000 "
                              "rad (held there 0.1 s while the error stayed at 5.000 px): unwinding it by +6.283 rad")
    assert j.blocked[-1]["action"] == "unwind by +6.2832 rad"
    j.unwind_ended({"points_back": True})
    assert j.blocked[-1]["points_back"] is True
    # afresh: a full window again before the same joint is judged blocked, and the pause was no feature loss
    assert j.judge(7, 1.0, 5.0, "features lost: dot 1", limited=(5,), q=np.full(6, LOW)) == CONTINUE
    assert [v.kind for v in hold(j, 5, LOW + 0.01, steps=5, first_step=8, t0=1.02)] == ["continue"] * 5


def test_a_joint_unwound_before_and_blocked_again_ends_the_run():
    j = limit_judge({"unwind": True})
    assert hold(j, 5, LOW + 0.01)[-1].unwind
    j.unwind_ended({})
    verdict = hold(j, 5, LOW + 0.01, first_step=20, t0=2.0)[-1]
    assert verdict.exit_code == ExitCode.ABORTED
    assert verdict.reason.endswith("unwinding cannot help: it was unwound before and is blocked again")
    assert j.blocked[-1]["action"] == "ended: it was unwound before and is blocked again"


def test_a_turn_that_would_leave_the_range_is_refused_for_that_reason_even_after_an_unwind():
    j = limit_judge({"unwind": True})
    assert hold(j, 3, LOW)[-1].unwind  # +2 pi: LOW + 2 pi, within the margin of the upper limit
    j.unwind_ended({})
    verdict = hold(j, 3, LOW + 0.09, first_step=20, t0=2.0)[-1]  # +2 pi would pass the upper limit's margin
    assert verdict.reason.endswith(f"unwinding cannot help: turned by 2 pi it would be at {LOW + 0.09 + TWO_PI:.3f} "
                                   f"rad, outside [{LOW:.3f}, {NARROW[1]:.3f}] rad")


def test_once_the_unwinds_are_spent_a_blocked_joint_ends_the_run():
    j = limit_judge({"unwind": True, "max_unwinds": 1})
    assert hold(j, 5, LOW + 0.01)[-1].unwind
    j.unwind_ended({})
    verdict = hold(j, 4, LOW + 0.01, first_step=20, t0=2.0)[-1]
    assert verdict.reason.endswith("unwinding cannot help: task.limits.max_unwinds (1) are spent")
    j = limit_judge({"unwind": True, "max_unwinds": 2})
    assert hold(j, 5, LOW + 0.01)[-1].unwind
    j.unwind_ended({})
    assert hold(j, 4, LOW + 0.01, first_step=20, t0=2.0)[-1].unwind  # the second of two


def test_a_judge_without_position_limits_never_judges_a_joint_blocked():
    j = judge(task={"limits": {"blocked_after_s": 0.1}}, schedule={"reprobe_on_stall": False})
    assert all(v == CONTINUE for v in hold(j, 5, 0.0, steps=20))
    with pytest.raises(AssertionError, match=r"^a joint is judged blocked only against its limits(\n|$)"):
        j._at_limit(1, Blocked(5, 0.0, 0.0, "lower", 1.0, 1.0))


# ----- a tracking task -----------------------------------------------------------------------------
TRACK = {"duration_s": 0.1, "settle_px": 2.0, "settle_hold_s": 0.04, "lost_px": 20.0}


def track_run(errors, zero_reasons=None, true_errors=None, schedule=None) -> tuple[Judge, list[Verdict]]:
    j = judge(task={"track": TRACK, "max_steps": 2}, schedule=schedule)
    truths = None if true_errors is None else [{"error_px": e} for e in true_errors]
    return j, run(j, errors, zero_reasons, truths=truths)


def test_a_tracking_task_runs_its_duration_and_converges_when_the_error_settled():
    """Neither max_steps (2) nor tolerance_px ends it: the duration does, scored from the first step."""
    errors = [5.0, 1.0, 1.0, 1.0, 0.5, 3.0, 0.5, 0.5, 0.5]
    j, verdicts = track_run(errors, true_errors=[4.0, 2.0, 2.0, 2.0, 1.0, 1.0, 1.0, 1.0, 1.0])
    assert [v.kind for v in verdicts] == ["continue"] * 5 + ["converged"]  # t = 0.1 s at the 6th step
    assert verdicts[-1].reason == ("tracking: 0.1 s, settled after 0.06 s, RMS 2.151 px after, "
                                   "0 lost-track events")  # settled at t = 0.06: 1.0 px since 0.02
    score = j.tracking.result()
    assert score["rms_error_px"] == pytest.approx(np.sqrt((0.25 + 9.0) / 2))
    assert score["rms_true_error_px"] == pytest.approx(1.0)  # the truth's error_px, from the settling on


def test_a_tracking_task_scores_the_commands_and_the_measured_joint_speeds_after_settling():
    j = judge(task={"track": TRACK, "max_steps": 2})
    commands = [[0.0, 9.0], [0.0, 9.0], [0.1, 0.0], [0.3, -0.2], [0.2, 0.1]]  # settled at the 3rd: scored after
    for k, u in enumerate(commands):
        j.judge(k + 1, k * DT, 1.0, None, u=np.array(u), q_dot=-2 * np.array(u))
    score = j.tracking.result()
    assert score["peak_joint_velocity_rad_s"] == pytest.approx([0.3, 0.2])
    assert score["peak_measured_joint_velocity_rad_s"] == pytest.approx([0.6, 0.4])
    assert score["peak_joint_acceleration_rad_s2"] == pytest.approx([0.2 / DT, 0.3 / DT])  # from the 3rd step's u


def test_a_tracking_task_that_never_settles_fails_not_converged_at_its_end():
    _, verdicts = track_run([5.0] * 10)
    assert verdicts[-1] == Verdict.failed("tracking: never settled below 2.0 px for 0.04 s in 0.1 s "
                                          "(error 5.000 px)", ExitCode.NOT_CONVERGED)
    assert len(verdicts) == 6


def test_tracking_scores_a_step_without_features_as_lost_and_keeps_the_feature_loss_timeout():
    j, verdicts = track_run([1.0, 1.0, 1.0, 1.0, 9.0, 1.0], zero_reasons=[None] * 4 + ["features lost: dot 2", None])
    assert verdicts[-1].reason.endswith("1 lost-track events")  # the lost step, not its stale 9 px
    assert j.tracking.result()["rms_error_px"] == pytest.approx(1.0)
    _, verdicts = track_run([1.0] * 10, zero_reasons=[None] + ["features lost"] * 9,
                            schedule={"feature_loss_timeout_s": 0.03})
    assert verdicts[-1] == Verdict.failed("stopped at step 4: features lost, for longer than "
                                          "schedule.feature_loss_timeout_s (0.03 s)", ExitCode.ABORTED)


def test_a_tracking_task_that_settles_at_its_last_step_has_no_rms_after_settling():
    _, verdicts = track_run([5.0, 5.0, 1.0, 1.0, 1.0, 1.0])  # below 2 px from t = 0.04, settled at 0.08
    assert verdicts[-1].reason == ("tracking: 0.1 s, settled after 0.08 s, RMS 1.000 px after, "
                                   "0 lost-track events")
    _, verdicts = track_run([5.0, 5.0, 5.0, 1.0, 1.0, 1.0])  # below from t = 0.06: settled at the last step
    assert verdicts[-1].reason == "tracking: 0.1 s, settled after 0.10 s, RMS - px after, 0 lost-track events"


# ----- the bounds, at exactly their value (times that are exact in binary) --------------------------
def test_each_bound_is_passed_only_beyond_it():
    # the run time limit: failed after 0.5 s, not at it
    j = judge(safety={"max_run_time_s": 0.5})
    assert j.judge(1, 0.5, 5.0, None) == CONTINUE and j.judge(2, 0.75, 5.0, None).exit_code == ExitCode.NOT_CONVERGED
    # the feature-loss timeout: a zero for safety lasting 0.5 s is not yet too long
    j = judge(schedule={"feature_loss_timeout_s": 0.5})
    assert [j.judge(k + 1, 0.25 * k, float("nan"), "lost").kind for k in range(4)] == ["continue"] * 3 + ["failed"]
    # the tolerance: an error at it is not below it
    j = judge(task={"hold_steps": 2, "tolerance_px": 0.25})
    assert [j.judge(k + 1, 0.02 * k, 0.25, None).kind for k in range(4)] == ["continue"] * 4
    # the workspace: a camera at its bound is still inside
    j = judge(safety={"workspace": {"min_xyz": [-1.0, -1.0, 0.0], "max_xyz": [1.0, 1.0, 1.0]}})
    at_bound = {"cam2world": np.array([[1, 0, 0, 1.0], [0, 1, 0, -1.0], [0, 0, 1, 1.0], [0, 0, 0, 1]])}
    assert j.judge(1, 0.0, 5.0, None, at_bound) == CONTINUE
