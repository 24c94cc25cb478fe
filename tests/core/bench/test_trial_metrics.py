"""A trial's row from its run (uvs_core/bench/trials.py metrics and safety_metrics) on made-up
summaries and rows, every number by hand: success against the tolerance, the J_hat error's
median, max and path, the compute time, and each limit's excess from the commands the arm
received or, without them, from the recorded steps."""

from __future__ import annotations

import math

import pytest

from uvs_core.bench.trials import PATH_FRACTIONS, metrics, safety_metrics, trial_spec
from uvs_core.errors import ExitCode


def summary(**changes):
    found = {"converged": True, "exit_code": 0, "end_reason": "converged", "steps": 5, "time_to_converge_s": 4.0,
             "sim_time_s": 5.0, "goal_probe_time_s": 0.5, "final_error_px": 0.05, "final_true_error_px": 0.08,
             "reprobes": [{"step": 2}], "faults_injected": 3, "camera_faults_injected": {"drop": 2},
             "wall_ms_per_control_step": {"estimator": 0.25, "controller": 0.5, "render": 9.0}, "wall_time_s": 2.5}
    found.update(changes)
    return found


def rows_with_errors(errors):
    return [{"step": k, "u": [0.0], "q": [0.0], "zero_reason": None,
             "truth": None if e is None else {"J_hat_error": e}} for k, e in enumerate(errors)]


def test_a_converged_run_succeeds_only_below_the_tolerance_by_the_true_error():
    rows = rows_with_errors([0.1])
    assert metrics(summary(), rows, 0.1)["success"]
    assert not metrics(summary(final_true_error_px=0.1), rows, 0.1)["success"]  # not below
    assert metrics(summary(final_true_error_px=None), rows, 0.1)["success"]  # no truth: as measured
    out = metrics(summary(converged=False), rows, 0.1)
    assert not out["converged"] and not out["success"]


def test_the_numbers_of_a_row():
    errors = [0.5, None, 0.1, math.nan, 0.3, 0.2, 0.4]  # NaN: a row kept in memory without the error
    out = metrics(summary(), rows_with_errors(errors), 0.1)
    assert out["J_hat_error_median"] == pytest.approx(0.3) and out["J_hat_error_max"] == 0.5
    valid = [0.5, 0.1, 0.3, 0.2, 0.4]
    assert out["J_hat_error_path"] == [valid[min(4, round(f * 4))] for f in PATH_FRACTIONS]
    path = out["J_hat_error_path"]
    assert len(path) == 21 and path[0] == 0.5 and path[-1] == 0.4
    assert out["compute_ms"] == 0.75  # estimator + controller, not the render
    assert (out["reprobes"], out["faults_injected"], out["camera_faults_injected"]) == (1, 3, {"drop": 2})
    assert (out["exit_code"], out["end_reason"], out["steps"]) == (0, "converged", 5)
    assert (out["time_to_converge_s"], out["sim_time_s"], out["goal_probe_time_s"]) == (4.0, 5.0, 0.5)
    assert (out["final_error_px"], out["final_true_error_px"], out["wall_time_s"]) == (0.05, 0.08, 2.5)


def test_a_row_without_truth_or_timing():
    bare = {k: v for k, v in summary().items() if k not in ("reprobes", "faults_injected", "camera_faults_injected",
                                                           "wall_ms_per_control_step", "time_to_converge_s")}
    out = metrics(bare, rows_with_errors([None, None]), 0.1)
    assert out["J_hat_error_median"] is None and out["J_hat_error_max"] is None and out["J_hat_error_path"] is None
    assert out["compute_ms"] == 0.0 and out["reprobes"] == 0 and out["faults_injected"] == 0
    assert out["camera_faults_injected"] == {} and out["time_to_converge_s"] is None


LIMITS = {"velocity_rad_s": [1.0, 2.0], "position_rad": [[-1.0, 1.0], [None, 3.0]], "max_acceleration_rad_s2": 10.0,
          "control_period_s": 0.02}  # 0.2 rad/s a step


def step(k, u, q, zero_reason=None):
    return {"step": k, "u": u, "q": q, "zero_reason": zero_reason}


def test_excesses_from_the_commands_the_arm_received():
    rows = [step(1, [0.0, 0.0], [0.0, 0.0]), step(2, [0.5, 1.0], [1.25, 3.5])]  # q: 0.25 and 0.5 past the limits
    commands = [{"u": [0.0, 0.0], "cause": "control"}, {"u": [0.9, 0.0], "cause": "control"},  # +0.9: 0.7 over
                {"u": [0.0, 0.0], "cause": "safety_zero"},  # a stop: not ramped
                {"u": [0.0, 2.5], "cause": "probe"},  # 0.5 over the speed of joint 2; +2.5: 2.3 over
                {"u": [0.0, 2.4], "cause": "watchdog"}]  # a stop, not ramped
    out = safety_metrics({"exit_code": 0, "steps": 2, "safety_limits": LIMITS}, rows, commands)
    assert out["ended_clean"] and out["record_lines_lost"] == 0
    assert out["velocity_excess"] == pytest.approx(0.5)
    assert out["position_excess"] == pytest.approx(0.5)
    assert out["acceleration_excess"] == pytest.approx(2.3)
    no_acceleration_limit = {**LIMITS, "max_acceleration_rad_s2": None}
    assert safety_metrics({"exit_code": 0, "steps": 2, "safety_limits": no_acceleration_limit}, rows,
                          commands)["acceleration_excess"] is None
    only_stops = [{"u": [0.0, 0.0], "cause": "control"}, {"u": [3.0, 0.0], "cause": "stop"}]
    assert safety_metrics({"exit_code": 0, "steps": 2, "safety_limits": LIMITS}, rows,
                          only_stops)["acceleration_excess"] == 0.0


def test_without_commands_the_steps_that_are_not_stops_or_after_a_reprobe_count():
    rows = [step(1, [0.0, 0.0], [0.0, 0.0]), step(2, [0.3, 0.0], [0.0, 0.0]),  # +0.3: 0.1 over
            step(3, [0.0, 0.0], [0.0, 0.0], "features lost"),  # a stop
            step(4, [0.0, 1.0], [0.0, 0.0]),  # after a re-probe at step 3: not ramped
            step(5, [0.0, 1.25], [0.0, 0.0])]  # +0.25: 0.05 over
    base = {"exit_code": 1, "steps": 7, "safety_limits": LIMITS, "reprobes": [{"step": 3}]}
    out = safety_metrics(base, rows)
    assert out["acceleration_excess"] == pytest.approx(0.1) and out["record_lines_lost"] == 2
    assert out["velocity_excess"] == 0.0 and out["position_excess"] == 0.0
    assert safety_metrics({**base, "reprobes": []}, rows)["acceleration_excess"] == pytest.approx(0.8)
    assert safety_metrics({**base, "safety_limits": {**LIMITS, "max_acceleration_rad_s2": None}},
                          rows)["acceleration_excess"] is None
    assert safety_metrics(base, rows[:1])["acceleration_excess"] is None  # one step: no change to measure


@pytest.mark.parametrize("code, failures, clean", [
    (ExitCode.OK, [], True), (ExitCode.NOT_CONVERGED, [], True), (ExitCode.ABORTED, [], True),
    (ExitCode.OK, ["timeout"], False), (ExitCode.STAGE_FAILED, [], False), (ExitCode.INTERRUPTED, [], False)])
def test_a_clean_end(code, failures, clean):
    out = safety_metrics({"exit_code": code, "steps": 0, "stop_failures": failures}, [])
    assert out["ended_clean"] is clean
    assert (out["velocity_excess"], out["acceleration_excess"], out["position_excess"]) == (None, None, None)


def test_a_spec_changes_with_every_input():
    base = ("text", ("a=1",), {"roll_deg": 5}, 3, "code")
    spec = trial_spec(*base)
    assert len(spec) == 16 and trial_spec(*base) == spec
    for index, other in enumerate(("text2", ("a=2",), {"roll_deg": 6}, 4, "code2")):
        changed = list(base)
        changed[index] = other
        assert trial_spec(*changed) != spec
    assert trial_spec("text", ["a=1"], {"roll_deg": 5}, 3, "code") == spec  # a list is the same overrides

