"""The realtime schedule on a small kinematic world (uvs_core.testing.kinematic_world, no SAPIEN needed):
convergence, the timing report, capture-time pairing, and every way a run can go wrong leaving
the arm commanded to zero and the record intact."""

import json

import numpy as np
import pytest
from realtime_fakes import FAILURE_TIMES

from uvs_core.bench.trials import metrics
from uvs_core.records import JointState
from uvs_core.runtime import sampler as servo_sampler
from uvs_core.runtime.recorder import read_commands, read_steps
from uvs_core.runtime.runner import run_pipeline
from uvs_core.runtime.servo import FeatureSample
from uvs_core.testing import kinematic_world
from uvs_core.testing.kinematic_world import WORLDS, fake_pipeline

CONTROL_PERIOD_S = 0.02


def _run(host, tmp_path, **parts):
    result = run_pipeline(fake_pipeline(host, tmp_path, **parts))
    return result, read_steps(result.run_dir), WORLDS[-1]


def _last_command(world) -> np.ndarray:
    return world.commands[-1][2]


def test_converges_and_reports_timing(fake_host, tmp_path):
    result, rows, world = _run(fake_host, tmp_path)
    summary = result.summary
    assert result.exit_code == 0, summary["end_reason"]
    assert summary["converged"] and summary["final_error_px"] < 0.1
    assert np.all(_last_command(world) == 0)
    timing = summary["schedule_timing"]
    assert set(timing["threads"]) == {"controller", "estimator", "features", "arm"}
    controller = timing["threads"]["controller"]
    assert controller["period_ms"] == pytest.approx(20.0)
    assert controller["ticks"] >= len(rows)
    assert controller["achieved_period_ms"]["p50"] == pytest.approx(20.0, abs=2.0)
    # Bounds a broken timer would miss (a clock that stands still, counts in the wrong unit, or
    # measures nothing), loose enough for a loaded 2-core machine.
    periods = controller["achieved_period_ms"]
    assert periods["p50"] <= periods["p99"] <= periods["max"] and periods["max"] < 20.0 * 50
    assert 0.0 <= controller["jitter_p99_ms"] < 20.0 * 10
    compute = controller["compute_ms"]
    assert 0.0 < compute["p50"] <= compute["p99"] <= compute["max"] and compute["p50"] < 20.0
    assert 0 <= controller["deadline_misses"] < controller["ticks"] / 2
    # features age by at least the fake camera's 5 ms render before the controller uses them
    assert 4.0 < timing["feature_latency_ms"]["p50"] < 250.0
    assert timing["threads"]["features"]["compute_ms"]["p50"] >= 4.0
    assert timing["failed_thread"] is None and timing["threads_not_joined"] == []
    for name in ("controller", "arm"):  # real-time priority where allowed, and why not where refused
        assert timing["threads"][name]["os_priority"].startswith(("SCHED_FIFO", "normal: SCHED_FIFO refused"))
    assert timing["threads"]["features"]["os_priority"] == "normal"
    # the run directory holds the same report
    on_disk = json.loads((result.run_dir / "summary.json").read_text())
    assert on_disk["schedule_timing"]["threads"]["controller"]["ticks"] == controller["ticks"]
    assert all(row["zero_reason"] is None for row in rows[5:])


def test_frames_are_paired_with_the_joints_at_capture_not_at_delivery(fake_host, tmp_path, monkeypatch):
    """With 60 ms of camera latency the joint state when a frame arrives is far from the one it
    shows; the paired state must be the one at capture (interpolated from the history)."""
    pairs = {}

    class RecordingSample(FeatureSample):
        def __init__(self, features, joints: JointState, *rest, **named):
            super().__init__(features, joints, *rest, **named)
            # publishing builds a frozen copy through __init__ again: keep the first, made on arrival
            pairs.setdefault(features.frame_seq, (joints.q.copy(), WORLDS[-1].q.copy()))

    monkeypatch.setattr(servo_sampler, "FeatureSample", RecordingSample)  # the feature tick builds the samples
    result, rows, world = _run(fake_host, tmp_path, camera="latency_s: 0.06", schedule="max_feature_age_s: 0.3")
    assert result.exit_code == 0, result.summary["end_reason"]
    moving = [(world.captures[seq], paired, at_delivery) for seq, (paired, at_delivery) in pairs.items()
              if np.linalg.norm(at_delivery - world.captures[seq]) > 1e-3]
    assert len(moving) > 10
    paired_error = max(np.abs(paired - captured).max() for captured, paired, _ in moving)
    delivery_error = np.median([np.abs(delivered - captured).max() for captured, _, delivered in moving])
    # linear interpolation between samples 5 ms apart errs only where a new command bends the path
    assert paired_error < 1e-3 and paired_error < delivery_error / 10, (paired_error, delivery_error)
    pairing = result.summary["schedule_timing"]["joint_pairing"]
    assert pairing.get("interpolated", 0) + pairing.get("exact", 0) == len(pairs), pairing  # never clamped


def test_a_controller_that_raises_stops_the_arm_and_keeps_the_record(fake_host, tmp_path):
    FAILURE_TIMES.clear()
    result, rows, world = _run(fake_host, tmp_path,
                               controller="type: failing_proportional, gain: 3.0, fail_at_step: 30")
    summary = result.summary
    assert result.exit_code == 4
    assert "controller thread failed: RuntimeError: injected failure at step 30" in summary["end_reason"]
    assert [row["step"] for row in rows] == list(range(1, len(rows) + 1))
    assert sum(row["zero_reason"] is None for row in rows) == 29  # the controller's 30th call raised
    assert np.all(_last_command(world) == 0)
    # zero velocity reached the arm within one control period of the failure
    failed_at = FAILURE_TIMES[-1]
    first_zero = next(t for t, _, u in world.commands if t >= failed_at and np.all(u == 0))
    assert first_zero - failed_at < CONTROL_PERIOD_S
    assert all(np.all(u == 0) for t, _, u in world.commands if t >= first_zero)  # and it stayed stopped
    timing = summary["schedule_timing"]
    assert timing["failed_thread"] == "controller" and timing["threads_not_joined"] == []


def test_a_lost_dot_commands_zero_with_the_reason_then_aborts(fake_host, tmp_path):
    result, rows, world = _run(fake_host, tmp_path, features="lose_after_frames: 40")
    assert result.exit_code == 3
    assert "features lost: dot 3 left the image" in result.summary["end_reason"]
    zeroed = [row for row in rows if row["zero_reason"]]
    assert zeroed and all(np.all(np.asarray(row["u"]) == 0) for row in zeroed)
    assert "dot 3 left the image" in zeroed[-1]["zero_reason"]
    assert np.all(_last_command(world) == 0)


def test_stale_features_command_zero_then_abort(fake_host, tmp_path):
    result, rows, world = _run(fake_host, tmp_path, camera="freeze_after_frames: 40")
    assert result.exit_code == 3
    assert "features stale" in result.summary["end_reason"]
    assert rows[-1]["zero_reason"].startswith("features stale") and np.all(np.asarray(rows[-1]["u"]) == 0)
    assert np.all(_last_command(world) == 0)


def test_a_non_finite_command_is_replaced_by_zero(fake_host, tmp_path):
    result, rows, world = _run(fake_host, tmp_path,
                               controller="type: failing_proportional, gain: 3.0, fail_at_step: 25, failure: nan")
    assert result.exit_code == 3
    assert "non-finite" in result.summary["end_reason"]
    assert all(np.all(np.isfinite(u)) for _, _, u in world.commands)
    assert np.all(_last_command(world) == 0)


def test_a_camera_that_raises_fails_the_run_naming_the_thread(fake_host, tmp_path, monkeypatch):
    calls = [0]
    original = kinematic_world.FakeCamera.read

    def read(self):
        calls[0] += 1
        if calls[0] > 60:
            raise OSError("USB camera unplugged")
        return original(self)

    monkeypatch.setattr(kinematic_world.FakeCamera, "read", read)
    result, rows, world = _run(fake_host, tmp_path)
    assert result.exit_code == 4
    assert result.summary["end_reason"] == "features thread failed: OSError: USB camera unplugged"
    assert rows and np.all(_last_command(world) == 0)


def test_a_stall_pauses_the_threads_reprobes_and_resumes(fake_host, tmp_path):
    """Stall recovery (a re-probe verdict): the controller commands zero for 2 s, the
    error stops falling, the threads are joined, the probes run again, servoing resumes."""
    result, rows, world = _run(fake_host, tmp_path,
                               controller="type: failing_proportional, gain: 3.0, fail_at_step: 20, failure: freeze",
                               schedule="reprobe_on_stall: true, stall_window_s: 0.5")
    summary = result.summary
    assert result.exit_code == 0, summary["end_reason"]
    assert len(summary["reprobes"]) >= 1 and summary["reprobes"][0]["step"] > 20
    assert [row["step"] for row in rows] == list(range(1, len(rows) + 1))
    controller = summary["schedule_timing"]["threads"]["controller"]
    # the pause for the probes is not counted as a controller period
    probing_s = 6 * 2 * 0.1  # six moves out and back at probe_duration_s
    assert controller["achieved_period_ms"]["max"] < 1000 * probing_s
    assert summary["schedule_timing"]["threads_not_joined"] == []


def test_latency_compensation_moves_the_features_on_by_the_joint_motion_since_capture():
    from uvs_core.records import Features, JacobianEstimate
    from uvs_core.runtime.servo import Commander

    seen = []

    class Recording:
        name = "recording"

        def command(self, inputs):
            seen.append(np.array(inputs.f))
            return np.zeros(2)

    J = np.array([[100.0, 0.0], [0.0, 50.0]])
    features = Features(f=np.array([10.0, 20.0]), valid=np.ones(1, bool), timestamp=1.0, seq=1)
    sample = FeatureSample(features, JointState(np.array([0.1, 0.2]), np.zeros(2), 1.0, 1))
    now = JointState(np.array([0.15, 0.1]), np.zeros(2), 1.08, 2)
    for compensate in (False, True):
        ranges = np.tile([-3.0, 3.0], (2, 1))
        commander = Commander(Recording(), np.zeros(2), np.ones(2), ranges, 0.02, 0.25, compensate)
        u, reason = commander.command(sample, JacobianEstimate(J, 1.0, 1), now, 1.08)
        assert reason is None
    np.testing.assert_allclose(seen[0], [10.0, 20.0])  # the paper's law: the features as seen
    np.testing.assert_allclose(seen[1], [10.0 + 100 * 0.05, 20.0 - 50 * 0.1])


def test_after_a_watchdog_zero_the_next_command_ramps_from_rest(fake_host, tmp_path):
    """A controller silent past the hold time while the arm moves gets the arm stopped by the arm
    thread's watchdog; when it resumes, its first command must start from rest within the
    acceleration limit (the guard is told of the watchdog's zero), not jump back to the speed it
    last commanded. commands.jsonl holds every command the arm received, the watchdog's zero
    included, so the limit can be checked from the record alone."""
    a_max, period = 4.0, CONTROL_PERIOD_S
    result, _, world = _run(fake_host, tmp_path, max_steps=120, extra=f"safety: {{max_acceleration_rad_s2: {a_max}}}\n",
                            controller="type: failing_proportional, gain: 3.0, fail_at_step: 8, failure: stall, "
                                       "stall_s: 0.2")
    assert result.summary["schedule_timing"]["watchdog_stops"] >= 1
    sent = [u for _, _, u in world.commands]
    pairs = list(zip(sent, sent[1:], strict=False))
    assert any(np.any(after) and not np.any(before) for before, after in pairs), "the run never resumed from a stop"
    step = a_max * period
    jumps = [float(np.max(np.abs(after - before))) for before, after in pairs if np.any(after)]
    assert max(jumps) <= step + 1e-9, f"a command changed by {max(jumps):.3f} rad/s in one period (limit {step})"
    received = read_commands(result.run_dir)
    assert received is not None and "watchdog" in {c["cause"] for c in received}
    np.testing.assert_array_equal([c["u"] for c in received], sent)  # every command the arm received, in order
    assert all(b["t"] >= a["t"] for a, b in zip(received, received[1:], strict=False))
    assert metrics(result.summary, read_steps(result.run_dir), 0.1, received)["acceleration_excess"] <= 1e-9
