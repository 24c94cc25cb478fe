"""The tracking task's score (uvs_core/runtime/tracking_score.py) on a synthetic record."""

from __future__ import annotations

import math

import numpy as np
import pytest

from uvs_core.config.model import TrackingConfig
from uvs_core.runtime.tracking_score import score_record

TRACK = TrackingConfig(duration_s=10.0, settle_px=1.0, settle_hold_s=0.1, lost_px=5.0)


def row(t, error, u=(0.0, 0.0), valid=(True,), true_error=None):
    return {"t": t, "error_px": error, "u": list(u), "q_dot": list(u), "valid": list(valid),
            "zero_reason": None if all(valid) else "features lost",
            "truth": {"error_px": error if true_error is None else true_error}}


def test_settle_rms_max_and_lost_events():
    dt = 0.02
    errors = [10.0 - k for k in range(10)]  # falling: 10 .. 1 px, not yet settled
    errors += [0.5] * 10                    # 0.5 px from t = 0.2 s: settled at t = 0.2 + 0.1
    errors += [2.0, 6.0, 7.0, 2.0, 8.0, 2.0]  # after settling: two excursions beyond lost_px
    rows = [row(k * dt, e, u=(0.1 * k, 0.0)) for k, e in enumerate(errors)]
    rows.append(row(len(errors) * dt, float("nan"), u=(0.1 * len(errors), 0.0), valid=(False,)))  # a third event
    score = score_record(rows, TRACK)
    settle_index = 10 + 5  # the first step 0.1 s (5 steps) after the error fell below 1 px
    assert score["time_to_settle_s"] == pytest.approx(settle_index * dt)
    after = errors[settle_index + 1:]
    assert score["rms_error_px"] == pytest.approx(math.sqrt(np.mean(np.square(after))))
    assert score["max_error_px"] == 8.0
    assert score["lost_track_events"] == 3
    assert score["scored_steps"] == len(after)
    assert score["peak_joint_velocity_rad_s"] == pytest.approx([0.1 * len(errors), 0.0])
    assert score["peak_joint_acceleration_rad_s2"] == pytest.approx([0.1 / dt, 0.0])


def test_true_error_scored_apart_from_the_measured_one():
    rows = [row(k * 0.02, 0.1, true_error=0.3) for k in range(50)]
    score = score_record(rows, TRACK)
    assert score["rms_error_px"] == pytest.approx(0.1)
    assert score["rms_true_error_px"] == pytest.approx(0.3)


def test_never_settled():
    score = score_record([row(k * 0.02, 3.0) for k in range(100)], TRACK)
    assert not score["settled"] and score["time_to_settle_s"] is None and score["rms_error_px"] is None
