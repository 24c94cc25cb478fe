"""ServoRun.stats, what summary.json is made from, read off the run's own parts: the faults each
part injected, the command path's counts, the times of the commands the arm received, the
schedule's timing report and the tracking score (the score of the recorded steps); a run that
ended before its first step has nothing of its own to report, and one not prepared refuses to
command. (From stats to summary: test_run_stats.py.)"""

from __future__ import annotations

import numpy as np
import pytest
from checkout import ROOT

from uvs_core.config.load import load_pipeline
from uvs_core.runtime.progress import Progress
from uvs_core.runtime.recorder import RunRecorder, make_run_dir, read_commands, read_steps
from uvs_core.runtime.runner import run_pipeline
from uvs_core.runtime.servo_run import ServoRun
from uvs_core.runtime.session import RunSession
from uvs_core.runtime.tracking_score import score_record
from uvs_core.testing.kinematic_world import fake_pipeline


def projected(uvs_host, tmp_path, example: str, *overrides: str):
    return load_pipeline(ROOT / "examples" / example, uvs_host, [
        f"record.dir={tmp_path}", "record.name=run", "record.progress=false", "record.plots=false", *overrides])


def test_a_runs_faults_command_counts_and_command_times_reach_the_summary(uvs_host, tmp_path):
    """The fast pipeline on the projection backend, 60 steps, with feature outliers and dropped frames."""
    result = run_pipeline(projected(uvs_host, tmp_path, "four_dots_fast_projected.yaml", "task.max_steps=60",
                                    "faults.feature_outliers.rate=0.2", "faults.camera.drop.rate=0.1",
                                    "schedule.outlier_gate_px=3.0"))
    summary = result.summary
    assert summary["faults_injected"] > 0 and summary["outliers_gated"] > 0
    assert list(summary["camera_faults_injected"]) == ["drop"] and summary["camera_faults_injected"]["drop"] > 0
    commands = read_commands(result.run_dir)
    assert commands and len(commands) > summary["steps"]
    zeros = sum(command["cause"] == "safety_zero" for command in commands)  # stale features: a dropped frame
    assert zeros > 0 and summary["command_path"] == {"safety_zeros": zeros, "relimited_after_stop": 0,
                                                     "relimited_after_superseded": 0, "dropped_after_halt": 0,
                                                     "driver_clamped": 0}
    times = [command["t"] for command in commands]
    assert all(isinstance(t, float) for t in times) and times == sorted(times)


@pytest.fixture
def unprepared(fake_host, tmp_path):
    pipeline = fake_pipeline(fake_host, str(tmp_path), mode="lockstep")
    recorder = RunRecorder(make_run_dir(pipeline.config.record, 10))
    with RunSession(pipeline) as session:
        yield ServoRun(session, pipeline.config, recorder, Progress(False))
    recorder.close()


def test_a_run_ended_before_its_first_step_reports_nothing_of_its_own(unprepared):
    stats = unprepared.stats()
    assert (stats.converged, stats.end_reason, stats.steps, stats.last_row) == (False, "", 0, {})
    assert stats.peak_joint_velocity_rad_s == 0.0 and stats.start_time_s is None and stats.tracking is None
    assert stats.reprobes == [] and stats.blocked_by_limit == [] and stats.schedule_timing is None


def test_a_run_not_prepared_refuses_to_command(unprepared):
    joints = unprepared.commands.read_state()
    with pytest.raises(AssertionError, match=r"^prepare\(\) creates the commander(\n|$)"):
        unprepared.command(None, None, joints, 0.0)


def test_the_schedules_timing_report_reaches_the_stats(unprepared):
    report = {"threads": {"controller": {"ticks": 3}}}
    unprepared.report_schedule_timing(report)
    assert unprepared.stats().schedule_timing is report


def test_the_tracking_score_of_the_stats_is_the_score_of_the_recorded_steps(uvs_host, tmp_path):
    """examples/track_moving.yaml for 1 s of tracking (the projection backend: ~1 s of wall time)."""
    pipeline = projected(uvs_host, tmp_path, "track_moving.yaml", "task.track.duration_s=1.0")
    result = run_pipeline(pipeline)
    assert result.exit_code == 0, result.summary["end_reason"]
    score = result.summary["tracking"]
    track = pipeline.config.task.track
    assert track is not None and score == score_record(read_steps(result.run_dir), track)
    assert len(score["peak_joint_velocity_rad_s"]) == 6 and max(score["peak_joint_acceleration_rad_s2"]) > 0
    assert np.all(np.array(score["peak_measured_joint_velocity_rad_s"]) > 0)
