"""What the servo loop's feature tick hands on, seen from outside a lockstep run: the timing
sections of the summary, every measured frame to the observer and the video, a frame handed out
again counted and not measured twice, injected outliers caught by the outlier gate; and the
commander's zero commands with their reasons."""

import numpy as np
import pytest

from uvs_core.config.model import ExcitationConfig
from uvs_core.errors import ExitCode
from uvs_core.records import Features, JacobianEstimate, JointState
from uvs_core.runtime.excitation import Excitation
from uvs_core.runtime.recorder import read_steps
from uvs_core.runtime.runner import run_pipeline
from uvs_core.runtime.servo import Commander, FeatureSample
from uvs_core.runtime.video import read_video
from uvs_core.testing import kinematic_world
from uvs_plugins.proportional import Proportional


def pipeline(host, tmp_path, video: bool = False, **parts):
    """The kinematic world's pipeline in lockstep, recording a video if asked."""
    return kinematic_world.fake_pipeline(host, tmp_path, mode="lockstep", record="video: true" if video else "",
                                         **parts)


class FrameCollector:
    def __init__(self):
        self.rows, self.frames = [], []

    def row(self, row):
        self.rows.append(row)

    def frame(self, frame):
        self.frames.append(frame)


def test_every_measured_frame_reaches_the_observer_and_the_video_and_is_timed(fake_host, tmp_path):
    observer = FrameCollector()
    result = run_pipeline(pipeline(fake_host, tmp_path, video=True), observer=observer)
    assert result.exit_code == ExitCode.OK, result.summary["end_reason"]
    timing, steps = result.summary["timing"], result.summary["steps"]
    assert set(timing) == {"physics", "render", "features", "estimator", "controller"}
    assert timing["render"]["calls"] == timing["features"]["calls"] == timing["controller"]["calls"] == steps
    assert 0 < timing["estimator"]["calls"] <= steps
    assert observer.rows == read_steps(result.run_dir)
    assert len(observer.frames) == steps
    assert all(isinstance(frame.image, np.ndarray) for frame in observer.frames)
    video = list(read_video(result.run_dir))
    assert [(index, t) for index, t, _ in video] == [(k, frame.timestamp) for k, frame in enumerate(observer.frames)]
    assert video[0][2].shape == (480, 640, 3)
    import cv2
    capture = cv2.VideoCapture(str(result.run_dir / "camera.avi"))
    assert capture.get(cv2.CAP_PROP_FPS) == pytest.approx(50.0)  # 1 / schedule.feature_period_s
    capture.release()


def test_a_frame_handed_out_again_is_counted_not_measured_and_the_arm_stops(fake_host, tmp_path):
    result = run_pipeline(pipeline(fake_host, tmp_path, camera="freeze_after_frames: 60"))
    assert result.exit_code == ExitCode.ABORTED and "features stale" in result.summary["end_reason"]
    timing = result.summary["timing"]
    repeated = timing["render"]["calls"] - timing["features"]["calls"]
    assert repeated > 50 and result.summary["frames_repeated"] == repeated
    assert kinematic_world.WORLDS[-1].commands[-1][2].tolist() == [0.0] * 6


def test_injected_outliers_are_caught_by_the_outlier_gate_and_the_run_converges(fake_host, tmp_path):
    result = run_pipeline(pipeline(fake_host, tmp_path, schedule="outlier_gate_px: 3.0",
                                   extra="faults: {feature_outliers: {rate: 0.05, min_px: 10, max_px: 20}}\n"))
    assert result.exit_code == ExitCode.OK, result.summary["end_reason"]
    gated = [row for row in read_steps(result.run_dir) if "outlier gate" in (row["zero_reason"] or "")]
    assert result.summary["outliers_gated"] >= len(gated) > 0


def test_the_commander_gives_zero_and_says_why_whenever_its_inputs_cannot_be_trusted():
    commander = Commander(Proportional(), f_star=np.zeros(2), velocity_limits=np.ones(1),
                          position_limits=np.array([[-3.0, 3.0]]), dt=0.02, max_feature_age_s=0.75)
    estimate, joints = JacobianEstimate(np.ones((2, 1)), 0.0, 1), JointState(np.zeros(1), np.zeros(1), 1.0, 1)

    def features(timestamp=1.0, valid=True):
        return FeatureSample(Features(f=np.array([1.0, 2.0]), valid=np.array([valid]), timestamp=timestamp, seq=1,
                                      lost_reason=None if valid else "dot 1 hidden"), joints)

    def command(sample):
        u, reason = commander.command(sample, estimate, joints, now=1.0)
        return u.tolist(), reason

    assert command(None) == ([0.0], "no features yet")
    assert command(features(valid=False)) == ([0.0], "features lost: dot 1 hidden")
    assert command(features(timestamp=0.0)) == ([0.0], "features stale: 1000 ms old (limit 750 ms)")
    assert command(features(timestamp=0.25))[1] is None  # exactly as old as the limit: still used
    u, reason = command(features())
    assert reason is None and u[0] < 0  # toward f* = 0 along J = [1, 1]


class ScriptedController:
    """Answers every command with `output` and keeps what it was given."""

    name = "scripted"

    def __init__(self, output):
        self.output, self.inputs = output, []

    def command(self, inputs):
        self.inputs.append(inputs)
        return self.output

    def error_norm(self, f, f_star):
        return float(np.linalg.norm(f - f_star))


def scripted_commander(output, n=1, **options):
    return Commander(ScriptedController(output), f_star=np.zeros(2), velocity_limits=np.ones(n),  # type: ignore[arg-type]
                     position_limits=np.tile([-3.0, 3.0], (n, 1)), dt=0.02, max_feature_age_s=0.25, **options)


def captured(q, timestamp=1.0):
    joints = JointState(np.array(q, float), np.zeros(len(q)), timestamp, 1)
    return FeatureSample(Features(f=np.array([1.0, 2.0]), valid=np.ones(1, bool), timestamp=timestamp, seq=1), joints)


def test_the_controller_gets_every_input_and_with_latency_compensation_features_moved_on_to_now():
    goal_jacobian, estimate = np.full((2, 1), 7.0), JacobianEstimate(np.array([[1.0], [2.0]]), 0.0, 1)
    now_joints = JointState(np.array([0.1]), np.zeros(1), 1.2, 2)
    for compensate, f_expected in ((False, [1.0, 2.0]), (True, [1.1, 2.2])):
        commander = scripted_commander([1], compensate_latency=compensate, goal_jacobian=goal_jacobian)
        u, reason = commander.command(captured([0.0]), estimate, now_joints, now=1.2)
        assert reason is None and u.dtype == np.float64 and u.tolist() == [1.0]
        [inputs] = commander.controller.inputs  # type: ignore[attr-defined]
        np.testing.assert_allclose(inputs.f, f_expected, rtol=1e-12)
        assert inputs.estimate is estimate and inputs.joints is now_joints and inputs.dt == 0.02
        assert inputs.f_star is commander.f_star and inputs.goal_jacobian is goal_jacobian
        assert inputs.velocity_limits is commander.velocity_limits
        assert inputs.position_limits is commander.position_limits


def test_features_exactly_as_old_as_the_limit_are_still_used():
    u, reason = scripted_commander([0.5]).command(captured([0.0], timestamp=0.75), JacobianEstimate(
        np.ones((2, 1)), 0.0, 1), captured([0.0]).joints, now=1.0)
    assert (u.tolist(), reason) == ([0.5], None)


@pytest.mark.parametrize("output, says", [([0.5, 0.5], "[0.5, 0.5]"), ([float("nan")], "[nan]")])
def test_a_mis_shaped_or_non_finite_controller_output_is_refused_and_zero_sent(output, says):
    u, reason = scripted_commander(output).command(captured([0.0]), JacobianEstimate(np.ones((2, 1)), 0.0, 1),
                                                   captured([0.0]).joints, now=1.0)
    assert u.tolist() == [0.0]
    assert reason == f"controller 'scripted' gave a non-finite or mis-shaped command {says}"


@pytest.mark.parametrize("fade_below_px, expected", [
    (0.0, [0.5, 1.0]),  # dither 2 x 0.9 at right angles: [0.9, 1.8] is past 1 rad/s, scaled back
    (5.0, [0.9, 1.8 * np.sqrt(5) / 5]),  # the error (sqrt(5) px) is below 5 px: the dither shrinks with it
])
def test_the_dither_is_added_after_the_controller_and_kept_within_the_velocity_limits(fade_below_px, expected):
    excitation = Excitation(ExcitationConfig(amplitude=2.0, fade_below_px=fade_below_px), np.random.default_rng(0))
    commander = scripted_commander([0.9, 0.0], n=2, excitation=excitation)
    estimate = JacobianEstimate(np.ones((2, 2)), 0.0, 1)
    u, reason = commander.command(captured([0.0, 0.0]), estimate, captured([0.0, 0.0]).joints, now=1.0)
    assert reason is None
    np.testing.assert_allclose(np.abs(u), expected, rtol=1e-9)
