"""Joint limits and large rotations on the real pipeline, in the pinhole kinematic world: a run
blocked by a joint at its limit ends naming it, or unwinds the joint by 2 pi and converges; the
image-space path turns a 180 deg rotation about the optical axis instead of retreating."""

import io
import json
import math

import numpy as np
import pytest

from uvs_core.runtime.progress import Progress
from uvs_core.runtime.runner import run_pipeline
from uvs_core.testing import kinematic_world as kw

LOW = -2 * math.pi + 0.25  # a 4 pi wrist range whose lower end the goal's q6 - 2 pi lies past
WRIST_4PI = f"pinhole: true, wrist_limits_rad: [{LOW}, {LOW + 4 * math.pi}]"


def near_the_limit():
    """q6 0.2 rad above its lower limit: the goal's image is 0.23 rad further the short way, past the limit."""
    start = kw.Q_GOAL.copy()
    start[5] = LOW + 0.2
    return start


def rows_of(result):
    return [json.loads(line) for line in (result.run_dir / "steps.jsonl").read_text().splitlines()]


def run(fake_host, tmp_path, name, **parts):
    parts.setdefault("mode", "lockstep")
    return run_pipeline(kw.fake_pipeline(fake_host, tmp_path, name=name, **parts))


def test_a_run_blocked_by_a_joint_at_its_limit_ends_early_naming_the_joint(fake_host, tmp_path):
    result = run(fake_host, tmp_path, "blocked", arm=WRIST_4PI, start=near_the_limit(), max_steps=400)
    summary = result.summary
    assert result.exit_code == 3
    reason = summary["end_reason"]
    assert "joint 6 (q[5]) at its lower limit" in reason and f"limit {LOW:.3f} rad" in reason, reason
    assert "unwinding cannot help: task.limits.unwind is off" in reason
    [event] = summary["blocked_by_limit"]
    assert event["joint"] == 5 and event["side"] == "lower" and event["limit_rad"] == pytest.approx(LOW)
    rows = rows_of(result)
    assert event["position_rad"] == pytest.approx(rows[-1]["q"][5])
    # within task.limits.blocked_after_s (2 s) of reaching the limit, well inside 5 s of servoing
    assert rows[-1]["t"] - rows[0]["t"] < 3.0


def test_without_the_blocked_test_the_same_run_sits_at_the_limit_until_max_steps(fake_host, tmp_path):
    result = run(fake_host, tmp_path, "unjudged", arm=WRIST_4PI, start=near_the_limit(), max_steps=400,
                 task="limits: {blocked_after_s: null}")
    assert result.exit_code == 1 and result.summary["end_reason"].startswith("not converged after 400 steps")
    assert result.summary["blocked_by_limit"] == []
    assert rows_of(result)[-1]["q"][5] == pytest.approx(LOW + 0.02, abs=1e-3)  # held at the margin


def test_unwinding_turns_the_wrist_by_2pi_to_the_same_pose_with_features_held_and_converges(fake_host, tmp_path):
    result = run(fake_host, tmp_path, "unwound", arm=WRIST_4PI, start=near_the_limit(), max_steps=1500,
                 task="limits: {unwind: true}")
    summary = result.summary
    assert result.exit_code == 0, summary["end_reason"]
    [event] = summary["blocked_by_limit"]
    assert event["action"] == "unwind by +6.2832 rad" and event["points_back"]
    assert event["unwound_to_rad"] - event["unwound_from_rad"] == pytest.approx(2 * math.pi, abs=2e-3)
    rows = rows_of(result)
    before = next(i for i, row in enumerate(rows) if row["step"] == event["step"])
    last, first = rows[before], rows[before + 1]
    assert first["q"][5] - last["q"][5] == pytest.approx(2 * math.pi, abs=0.05)
    # the same pose: the same image (the brake moved the arm a little), the goal and J_hat unchanged
    np.testing.assert_allclose(first["f"], last["f"], atol=2.0)
    assert first["f_star"] == last["f_star"] and first["J_hat"] == last["J_hat"]
    # no increment fed to the estimator spans the turn
    turns = [abs(inc["q1"][5] - inc["q0"][5]) for row in rows for inc in row["increments"]]
    assert max(turns) < 0.1
    causes = [json.loads(line)["cause"] for line in (result.run_dir / "commands.jsonl").read_text().splitlines()]
    assert causes.count("unwind") > 100
    assert rows[-1]["q"][5] == pytest.approx(kw.Q_GOAL[5], abs=0.01)


def test_unwinding_in_the_realtime_schedule_converges_too(fake_host, tmp_path):
    result = run(fake_host, tmp_path, "unwound_rt", mode="realtime", arm=WRIST_4PI, start=near_the_limit(),
                 max_steps=1500, task="limits: {unwind: true, unwind_speed_rad_s: 2.0}",
                 schedule="rate_factor: 2.0")
    assert result.exit_code == 0, result.summary["end_reason"]
    assert result.summary["blocked_by_limit"][0]["action"] == "unwind by +6.2832 rad"


def retreat_m(result) -> float:
    """How far the camera backed away along the goal's optical axis (the pinhole world's z joint), m."""
    return float(max(kw.Q_GOAL[2] - row["q"][2] for row in rows_of(result)))


def test_the_image_path_converges_on_a_180_deg_rotation_where_the_plain_law_retreats(fake_host, tmp_path):
    start = kw.Q_GOAL.copy()
    start[5] -= math.pi  # 180 deg about the optical axis
    arm = "pinhole: true, wrist_limits_rad: [-6.283, 6.283]"
    plain = run(fake_host, tmp_path, "plain", arm=arm, start=start, max_steps=1000)
    assert plain.exit_code != 0 and retreat_m(plain) > 1.0  # backed away until the z joint's limit
    path = run(fake_host, tmp_path, "path", arm=arm, start=start, max_steps=1000, task="path: {max_rotation_deg: 30}")
    assert path.exit_code == 0, path.summary["end_reason"]
    assert retreat_m(path) < 0.1


def test_the_progress_line_names_the_joint_held_at_its_limit():
    stream = io.StringIO()
    progress = Progress(True, stream)
    progress.note_limits("joint 6 at -6.013 rad, limit -6.033")
    progress.update(10, 0.2, 37.2, None, None)
    assert "[joint 6 at -6.013 rad, limit -6.033]" in stream.getvalue()
