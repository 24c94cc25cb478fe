"""The servo loop with a simulator's ground truth, on the kinematic world made a GroundTruthSource:
each step scored against the truth, the goal's truth in goal.json, the workspace bound, and the
judge's counting (hold_steps, the feature-loss timeout). The SAPIEN tests cover the same paths
on the real simulator, slower."""

import dataclasses
import json

import numpy as np
import pytest

from uvs_core import hookimpl
from uvs_core.errors import ExitCode
from uvs_core.jacobian import relative_error
from uvs_core.records import GroundTruth
from uvs_core.runtime.progress import Progress
from uvs_core.runtime.recorder import RunRecorder, make_run_dir, read_steps
from uvs_core.runtime.runner import run_pipeline
from uvs_core.runtime.servo_run import ServoRun
from uvs_core.runtime.session import RunSession
from uvs_core.runtime.timebase import SimulatedTime
from uvs_core.testing import builtin_host, kinematic_world
from uvs_core.testing.kinematic_world import Q_GOAL, SQUARE

CAMERA_AT = np.array([0.3, 0.1, 0.5])  # m, at q = 0; it moves 0.1234 m per rad of the first three joints


def camera_position(q):
    return CAMERA_AT + 0.1234 * np.asarray(q)[:3]


def true_jacobian(world, q):
    return world.A + world.B * np.cos(q - Q_GOAL)  # d/dq of image_points: B diag(cos)


class TruthArm(kinematic_world.FakeArm):
    """The fake arm reporting where its camera is and what it sees, like a simulator. (A subclass
    rather than a patch of FakeArm: isinstance checks against protocols are cached per class.)"""

    name = "truth_arm"

    def ground_truth(self) -> GroundTruth:
        world = self._world
        q = world.q.copy()
        cam2world = np.eye(4)
        cam2world[:3, 3] = camera_position(q)
        return GroundTruth(cam2world, world.image_points(q), true_jacobian(world, q))

    def true_jacobian(self, q):
        return true_jacobian(self._world, q)


class TruthArmPlugin:
    @hookimpl
    def uvs_register_stages(self, register):
        register(TruthArm)


@pytest.fixture(scope="module")
def truth_host():
    import realtime_fakes
    return builtin_host(realtime_fakes, TruthArmPlugin())


def pipeline(host, tmp_path, truth=True, **parts):
    """The kinematic world's pipeline in lockstep, on the truth arm unless `truth` is False."""
    return kinematic_world.fake_pipeline(host, tmp_path, mode="lockstep",
                                         arm_type="truth_arm" if truth else "fake_arm", **parts)


def test_each_step_is_scored_against_the_truth_and_the_progress_line_shows_both_errors(
        truth_host, tmp_path, monkeypatch):
    shown = []
    monkeypatch.setattr(Progress, "update", lambda self, *args: shown.append(args))
    result = run_pipeline(pipeline(truth_host, tmp_path))
    assert result.exit_code == ExitCode.OK, result.summary["end_reason"]

    goal = json.loads((result.run_dir / "goal.json").read_text())
    assert np.array(goal["truth"]["cam2world"])[:3, 3] == pytest.approx(camera_position(Q_GOAL))
    assert goal["truth"]["f"] == pytest.approx(SQUARE.tolist())  # what the world shows at the goal pose
    rows = read_steps(result.run_dir)
    for row in rows:
        truth = row["truth"]
        assert set(truth) == {"cam2world", "f", "J", "error_px", "translation_error_mm", "rotation_error_deg",
                              "J_hat_error"}
        assert truth["error_px"] == pytest.approx(np.linalg.norm(np.subtract(truth["f"], goal["truth"]["f"])))
        assert truth["J_hat_error"] == pytest.approx(relative_error(np.array(row["J_hat"]), np.array(truth["J"])))
    assert rows[-1]["truth"]["error_px"] < 0.2
    assert result.summary["final_true_error_px"] == rows[-1]["truth"]["error_px"]
    assert "truth" in result.summary["timing"] and "truth" in result.summary["wall_ms_per_control_step"]
    assert result.summary["timing"]["truth"]["calls"] == len(rows)
    assert shown == [(row["step"], row["t"], row["error_px"], row["truth"]["error_px"], row["zero_reason"])
                     for row in rows]


def workspace(low, high):
    return f"safety: {{workspace: {{min_xyz: {np.asarray(low).tolist()}, max_xyz: {np.asarray(high).tolist()}}}}}\n"


def test_a_camera_inside_the_workspace_runs_to_the_goal(truth_host, tmp_path):
    result = run_pipeline(pipeline(truth_host, tmp_path, extra=workspace(CAMERA_AT - 1, CAMERA_AT + 1)))
    assert result.exit_code == ExitCode.OK, result.summary["end_reason"]


@pytest.mark.parametrize("side", ["above the highest x", "below the lowest z"])
def test_a_camera_leaving_the_workspace_stops_the_run_at_that_step_saying_where_it_was(truth_host, tmp_path, side):
    low, high = CAMERA_AT - 1, CAMERA_AT + 1
    if side == "above the highest x":
        high[0] = camera_position(kinematic_world.Q_START)[0] - 0.001  # it starts just outside
    else:
        low[2] = camera_position(kinematic_world.Q_START)[2] + 0.001
    result = run_pipeline(pipeline(truth_host, tmp_path, extra=workspace(low, high)))
    assert result.exit_code == ExitCode.ABORTED
    row = read_steps(result.run_dir)[-1]
    assert row["step"] == result.summary["steps"] == 1
    position = np.round(np.array(row["truth"]["cam2world"])[:3, 3], 3).tolist()
    assert result.summary["end_reason"] == (f"stopped at step 1: the camera at {position} m left safety.workspace "
                                            f"(min {low.tolist()}, max {high.tolist()})")


def test_a_run_that_starts_at_the_goal_converges_after_exactly_hold_steps_steps(fake_host, tmp_path):
    result = run_pipeline(pipeline(fake_host, tmp_path, task="hold_steps: 4", start=Q_GOAL, truth=False,
                                   tolerance_px=1.0))
    assert result.exit_code == ExitCode.OK, result.summary["end_reason"]
    rows = read_steps(result.run_dir)
    assert all(row["error_px"] < 1.0 for row in rows)
    assert len(rows) == result.summary["steps"] == 4


def first_servo_frame(host, tmp_path, monkeypatch) -> int:
    """The extractor's frame count at the first servo step (after the goal's and the probes')."""
    seen = []
    end_step = ServoRun.end_step

    def noting_the_frame(self, *args):
        seen.append(self.session.features.frames)
        return end_step(self, *args)

    with monkeypatch.context() as patch:
        patch.setattr(ServoRun, "end_step", noting_the_frame)
        run_pipeline(pipeline(host, tmp_path / "count", truth=False, max_steps=1))
    return seen[0]


def test_features_lost_for_longer_than_a_short_timeout_stop_the_run_at_the_second_lost_step(fake_host, tmp_path,
                                                                                            monkeypatch):
    first = first_servo_frame(fake_host, tmp_path, monkeypatch)
    shown = []
    monkeypatch.setattr(Progress, "update", lambda self, *args: shown.append(args[-1]))
    result = run_pipeline(pipeline(fake_host, tmp_path, truth=False, features=f"lose_frames: [{first}, 100000]",
                                   schedule="feature_loss_timeout_s: 0.001"))
    assert shown == ["features lost: dot 3 glitched"] * 2  # the progress line says why the arm is held
    assert result.exit_code == ExitCode.ABORTED
    assert result.summary["end_reason"] == ("stopped at step 2: features lost: dot 3 glitched, for longer than "
                                            "schedule.feature_loss_timeout_s (0.001 s)")
    assert [row["zero_reason"] for row in read_steps(result.run_dir)] == ["features lost: dot 3 glitched"] * 2


def test_a_step_without_features_yet_is_recorded_unmeasured_with_its_reason(fake_host, tmp_path):
    """The realtime controller's first ticks can come before any features (its sample is None);
    driven here by hand on a prepared lockstep run."""
    config = pipeline(fake_host, tmp_path, truth=False)
    recorder = RunRecorder(make_run_dir(config.config.record, config.config.task.max_steps))
    with RunSession(config) as session:
        run = ServoRun(session, config.config, recorder, Progress(False))
        clock = SimulatedTime(session.arm)
        initialize = session.estimator.initialize
        session.estimator.initialize = lambda *args: dataclasses.replace(initialize(*args), seq=7, timestamp=-1.0)
        estimate = run.prepare(clock)
        # the core numbers estimates from 0 and stamps them, whatever the plugin says
        assert estimate.seq == 0 and estimate.timestamp > 0
        commander = run._commander  # the commander gets the arm's and the schedule's values
        assert commander is not None and np.array_equal(commander.position_limits, session.arm.position_limits)
        assert commander.dt == 0.02 and commander.max_feature_age_s == config.config.schedule.max_feature_age_s
        assert commander.compensate_latency is config.config.schedule.latency_compensation is True
        session.controller.error_norm = lambda f, f_star: 0.0  # a norm that would give a number even for NaN f
        verdict = run.end_step(clock.now(), None, session.arm.read_state(), np.zeros(6), "no features yet", estimate)
    recorder.close()
    [row] = read_steps(recorder.run_dir)
    assert row["f"] == [None] * 8 and row["error_px"] is None  # NaN, as strict JSON writes it
    assert row["valid"] is None and row["feature_age_s"] is None and row["zero_reason"] == "no features yet"
    assert run.stats().steps == 1 and verdict.kind == "continue"


def test_the_excitation_dithers_the_commands_from_its_own_seeded_stream(fake_host, tmp_path):
    def first_commands(name, extra=""):
        result = run_pipeline(pipeline(fake_host, tmp_path, truth=False, name=name, max_steps=5, extra=extra))
        assert result.exit_code == ExitCode.NOT_CONVERGED, result.summary["end_reason"]
        assert result.summary["steps"] == 5 and result.summary["end_reason"].startswith("not converged after 5 steps")
        return np.array([row["u"] for row in read_steps(result.run_dir)])

    plain = first_commands("plain")
    dithered = first_commands("dithered", "excitation: {amplitude: 0.3}\n")
    again = first_commands("again", "excitation: {amplitude: 0.3}\n")
    assert not np.allclose(dithered, plain) and np.array_equal(dithered, again)


def test_a_law_on_the_goal_jacobian_gets_the_one_probed_at_the_goal(fake_host, tmp_path):
    result = run_pipeline(pipeline(fake_host, tmp_path, truth=False,
                                   controller="type: proportional, gain: 3.0, jacobian: goal"))
    assert result.exit_code == ExitCode.OK, result.summary["end_reason"]
    goal = json.loads((result.run_dir / "goal.json").read_text())
    assert len(goal["goal_probes"]) == 12 and np.array(goal["goal_jacobian"]).shape == (8, 6)  # each joint, each way
    assert goal["goal_probe_time_s"] == result.summary["goal_probe_time_s"] > 0
    assert result.summary["schedule_timing"] is None  # a realtime report only
    assert not (result.run_dir / "camera.avi").exists()  # record.video is off


def test_the_run_time_limit_ends_the_run_at_the_first_step_past_it(fake_host, tmp_path):
    """Counted from the start pose: probing the goal Jacobian first (1.44 s here) is not in it."""
    result = run_pipeline(pipeline(fake_host, tmp_path, truth=False, tolerance_px=1e-9,
                                   controller="type: proportional, gain: 3.0, jacobian: goal",
                                   extra="safety: {max_run_time_s: 3.0}\n"))
    assert result.exit_code == ExitCode.NOT_CONVERGED and not result.summary["converged"]
    rows, start = read_steps(result.run_dir), result.summary["start_time_s"]
    assert start > 1.0 and len(rows) > 20
    assert rows[-1]["t"] - start > 3.0 >= rows[-2]["t"] - start  # since the first exploratory move
    assert result.summary["end_reason"] == ("run time limit: 3.0 s since the start pose (safety.max_run_time_s), "
                                            f"error {rows[-1]['error_px']:.3f} px")


def test_a_step_held_on_stale_features_still_records_their_error(fake_host, tmp_path):
    """Stale or lost features hold the arm, but what was seen is still measured (NaN only for a
    lost dot's own coordinates)."""
    result = run_pipeline(pipeline(fake_host, tmp_path, truth=False, camera="freeze_after_frames: 60"))
    stale = [row for row in read_steps(result.run_dir) if row["zero_reason"] and "stale" in row["zero_reason"]]
    assert stale and all(isinstance(row["error_px"], float) and row["error_px"] > 0 for row in stale)


@pytest.mark.parametrize("estimator, has_std", [("type: broyden", False), (kinematic_world.ESTIMATOR, True)])
def test_J_std_is_recorded_only_for_an_estimator_with_a_covariance(fake_host, tmp_path, estimator, has_std):
    result = run_pipeline(pipeline(fake_host, tmp_path, truth=False, estimator=estimator, max_steps=3))
    assert result.exit_code == ExitCode.NOT_CONVERGED, result.summary["end_reason"]
    assert len(read_steps(result.run_dir)) == 3
    for row in read_steps(result.run_dir):
        assert (np.array(row["J_std"]).shape == (8, 6)) if has_std else row["J_std"] is None


def test_a_run_that_fails_before_the_start_pose_has_no_start_time(fake_host, tmp_path):
    result = run_pipeline(pipeline(fake_host, tmp_path, truth=False, features="lose_after_frames: 0"))
    assert result.exit_code == ExitCode.ABORTED and "goal image" in result.summary["end_reason"]
    assert result.summary["start_time_s"] is None and result.summary["time_to_converge_s"] is None
