"""Tracking a moving target on the real pipeline (examples/track_moving.yaml, the projection
backend, lockstep): feed-forward of the estimated target motion removes the proportional law's
lag, and bad trajectories are refused at validate time with their place in the file."""

from __future__ import annotations

import json
import re

import pytest
from checkout import ROOT
from cli import uvs

from uvs_core.config.model import TrackingConfig
from uvs_core.runtime.recorder import read_steps
from uvs_core.runtime.tracking_score import score_record

EXAMPLE = ROOT / "examples" / "track_moving.yaml"


def tracked(tmp_path, name: str, *overrides: str) -> dict:
    result = uvs("run", str(EXAMPLE), "--set", f"record.dir={tmp_path}", "--set", f"record.name={name}",
                 "--set", "record.progress=false", *[a for o in overrides for a in ("--set", o)])
    assert result.returncode == 0, result.stderr + result.stdout
    return json.loads((tmp_path / name / "summary.json").read_text())["tracking"]


@pytest.mark.slow
def test_feed_forward_removes_the_steady_state_lag(tmp_path):
    """30 px/s, gain 2: a proportional law lags by about 30 / 2 = 15 px; with the estimated target
    velocity fed forward the image stays on the goal image."""
    with_ff = tracked(tmp_path, "ff")
    without = tracked(tmp_path, "no_ff", "controller.feed_forward=false")
    assert with_ff["lost_track_events"] == 0
    assert with_ff["rms_true_error_px"] < 1.0
    assert without["rms_true_error_px"] > 10.0


@pytest.mark.slow
def test_the_summarys_tracking_score_is_the_score_of_the_recorded_steps(tmp_path):
    score = tracked(tmp_path, "ff", "task.track.duration_s=3.0")
    track = TrackingConfig(duration_s=3.0, settle_px=2.0, settle_hold_s=0.5, lost_px=20.0)  # the example's
    assert score == score_record(read_steps(tmp_path / "ff"), track)
    assert len(score["peak_joint_velocity_rad_s"]) == 6 and max(score["peak_joint_acceleration_rad_s2"]) > 0
    assert len(score["peak_measured_joint_velocity_rad_s"]) == 6


@pytest.mark.parametrize("motion, message", [
    ("{type: circular, radius_m: 0.1, period_s: -2}", "period_s"),
    ("{type: spiral, velocity_m_s: [0, 0.1]}", "spiral"),
    ("{type: linear, velocity_m_s: [0, 5.0]}", "beyond what the arm can follow"),
])
def test_bad_trajectories_exit_2_at_validate_time(tmp_path, motion, message):
    text = re.sub(r"    target_motion:\n(      .*\n)+", f"    target_motion: {motion}\n", EXAMPLE.read_text())
    assert "target_motion: {" in text
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    result = uvs("validate", str(path))
    assert result.returncode == 2, result.stdout + result.stderr
    assert message in result.stderr and "bad.yaml:" in result.stderr, result.stderr
