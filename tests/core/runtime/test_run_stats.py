"""summary.json from a run's statistics alone (stats.build_summary): how it ended, in its own
words for an error of uvs and with the error's type for any other, the exit status, and the
times read off the last row."""

from __future__ import annotations

import pytest

from uvs_core.errors import ExitCode, RunAborted
from uvs_core.runtime.stats import RunStats, build_summary

LAST_ROW = {"t": 12.5, "error_px": 0.07, "truth": {"error_px": 0.06, "translation_error_mm": 0.4,
                                                    "rotation_error_deg": 0.03}}


def test_a_converged_run_is_summarised_from_its_stats_and_last_row():
    stats = RunStats(converged=True, end_reason="||f* - f|| = 0.07 px", steps=600, last_row=LAST_ROW,
                     start_time_s=2.5)
    summary = build_summary(stats, None, ExitCode.OK, wall_s=3.0)
    assert (summary["converged"], summary["end_reason"], summary["exit_code"]) == (True, "||f* - f|| = 0.07 px", 0)
    assert summary["sim_time_s"] == 12.5 and summary["time_to_converge_s"] == pytest.approx(10.0)
    assert (summary["final_error_px"], summary["final_true_error_px"], summary["final_translation_error_mm"],
            summary["final_rotation_error_deg"]) == (0.07, 0.06, 0.4, 0.03)
    assert summary["wall_time_s"] == 3.0 and "tracking" not in summary


@pytest.mark.parametrize("error, reason", [
    (ValueError("the estimate is not finite"), "ValueError: the estimate is not finite"),  # any error: with its type
    (RunAborted("the camera left safety.workspace"), "the camera left safety.workspace"),  # uvs's own: its words
])
def test_a_run_ended_by_an_error_is_not_converged_and_says_why(error, reason):
    stats = RunStats(converged=True, end_reason="converged", steps=3, last_row=LAST_ROW, start_time_s=2.5)
    summary = build_summary(stats, error, ExitCode.STAGE_FAILED, wall_s=1.0)
    assert summary["end_reason"] == reason and summary["exit_code"] == ExitCode.STAGE_FAILED
    assert summary["converged"] is False and summary["time_to_converge_s"] is None


def test_every_count_of_the_stats_reaches_its_key_of_the_summary():
    """Distinct values in every field: each lands under its own key (docs/record-format.md)."""
    counts = {"goal_probe_time_s": 3.25, "faults_injected": 4, "frames_repeated": 5, "samples_unchanged": 6,
              "camera_faults_injected": {"drop": 7}, "outliers_gated": 8, "peak_joint_velocity_rad_s": 0.9,
              "commands_limited": {"velocity": 10}, "command_path": {"watchdog_zeros": 11},
              "safety_limits": {"velocity_rad_s": [1.0]}, "reprobes": [{"step": 12}],
              "blocked_by_limit": [{"step": 13}], "schedule_timing": {"jitter_ms": 0.1},
              "stop_failures": ["stop failed"], "tracking": {"settled": True}}
    timing = {"features": {"total_s": 0.5}, "estimator": {"total_s": 0.25}}
    stats = RunStats(converged=False, end_reason="not converged", steps=250, last_row=LAST_ROW, start_time_s=2.5,
                     timing=timing, **counts)
    summary = build_summary(stats, None, ExitCode.NOT_CONVERGED, wall_s=9.0)
    assert {key: summary[key] for key in counts} == counts
    assert summary["steps"] == 250 and summary["start_time_s"] == 2.5 and summary["timing"] == timing
    assert summary["wall_ms_per_control_step"] == {"features": 2.0, "estimator": 1.0}  # total / steps, ms
    assert set(summary) == {*counts, "converged", "end_reason", "exit_code", "steps", "sim_time_s", "start_time_s",
                            "time_to_converge_s", "final_error_px", "final_true_error_px",
                            "final_translation_error_mm", "final_rotation_error_deg", "wall_time_s",
                            "wall_ms_per_control_step", "timing"}


def test_the_cost_per_step_of_a_one_step_run_is_its_whole_cost():
    stats = RunStats(steps=1, last_row=LAST_ROW, timing={"features": {"total_s": 0.004}})
    summary = build_summary(stats, None, ExitCode.NOT_CONVERGED, wall_s=1.0)
    assert summary["wall_ms_per_control_step"] == {"features": 4.0}
