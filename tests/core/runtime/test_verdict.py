"""The judge on its own, one verdict each: go on, converged after exactly hold_steps steps below
tolerance, failed at the step limit and at the run time limit (exit 1), failed when a zero for
safety lasts past the feature-loss timeout and when the camera leaves the workspace (exit 3),
re-probe when the error stalls; and what a re-probe leaves in the summary."""

from types import SimpleNamespace

import numpy as np
import pytest

from uvs_core.config.model import SafetyConfig, ScheduleConfig, TaskConfig, Workspace
from uvs_core.errors import ExitCode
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
