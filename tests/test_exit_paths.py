"""On every way out of a run, in both schedules, the arm is commanded to zero velocity: asserted
on what the (fake) arm received last, not on what the code meant to send. Signals are in
test_record_integrity.py (lockstep) and test_realtime_signals.py (realtime); lost features in
test_feature_loss.py."""

import os
import signal
import time

import pytest

from uvs_core.context import seeded_rng
from uvs_core.errors import DeviceError, ExitCode, RunAborted
from uvs_core.runtime.runner import run_pipeline
from uvs_core.runtime.session import RunSession, TerminationSignals
from uvs_core.testing import kinematic_world

ZERO = [0.0] * 6
SLOW = kinematic_world.ESTIMATOR + ", fail_at_update: 10"
NEVER_DONE = {"tolerance_px": 1e-9}  # the run is still going when the injected failure comes, however fast it is

# name: (pipeline parts, exit status, words in the end reason)
PATHS = {
    "converged": ({}, ExitCode.OK, "< 0.1 px"),
    "not converged": ({"max_steps": 40}, ExitCode.NOT_CONVERGED, "not converged after 40 steps"),
    "controller raises": ({"controller": "type: failing_proportional, gain: 3.0, fail_at_step: 20", **NEVER_DONE},
                          ExitCode.STAGE_FAILED, "injected failure at step 20"),
    "estimator raises": ({"estimator": SLOW.replace("type: kalman", "type: failing_kalman"), **NEVER_DONE},
                         ExitCode.STAGE_FAILED, "failing_kalman: bug at update"),
    "feature extractor raises": ({"features": "raise_at_frame: 120", **NEVER_DONE}, ExitCode.STAGE_FAILED,
                                 "fake_dots: bug at frame 120"),
    "camera raises": ({"camera": "raise_at_frame: 120", **NEVER_DONE}, ExitCode.STAGE_FAILED, "USB transfer failed"),
    "a probe cannot start": ({"features": "lose_after_frames: 5"}, ExitCode.ABORTED,
                             "before exploratory move"),
    "teaching fails": ({"features": "lose_after_frames: 0"}, ExitCode.ABORTED, "goal image"),
}


@pytest.mark.parametrize("mode", ["lockstep", "realtime"])
@pytest.mark.parametrize("path", PATHS)
def test_the_arm_is_commanded_to_zero_on_every_way_out(fake_host, tmp_path, mode, path):
    parts, exit_code, reason = PATHS[path]
    worlds = len(kinematic_world.WORLDS)
    result = run_pipeline(kinematic_world.fake_pipeline(fake_host, str(tmp_path / "runs"), name="run", mode=mode,
                                                        **parts))
    assert result.exit_code == exit_code and reason in result.summary["end_reason"], result.summary["end_reason"]
    world = kinematic_world.WORLDS[-1]
    assert len(kinematic_world.WORLDS) == worlds + 1 and world.commands, "the arm got no command at all"
    assert world.commands[-1][2].tolist() == ZERO
    assert result.summary["stop_failures"] == []


@pytest.mark.parametrize("mode", ["lockstep", "realtime"])
def test_a_dot_lost_at_rest_before_a_probe_is_waited_for_up_to_the_feature_loss_timeout(fake_host, tmp_path, mode):
    # frame 1 is the goal image, frame 2 the start of the first probe: a dot lost there for a few
    # frames is waited for and the run goes on; lost for longer than the timeout, the run ends
    # before that probe moves the arm
    brief = run_pipeline(kinematic_world.fake_pipeline(fake_host, str(tmp_path / "runs"), name="brief", mode=mode,
                                                       features="lose_frames: [2, 6]"))
    assert brief.exit_code == ExitCode.OK, brief.summary["end_reason"]
    lost = run_pipeline(kinematic_world.fake_pipeline(fake_host, str(tmp_path / "runs"), name="lost", mode=mode,
                                                      features="lose_frames: [2, 100000]"))
    assert lost.exit_code == ExitCode.ABORTED
    assert "before exploratory move 1: dot 3 glitched (waited schedule.feature_loss_timeout_s" in \
        lost.summary["end_reason"]
    assert kinematic_world.WORLDS[-1].commands[-1][2].tolist() == ZERO


@pytest.mark.parametrize("mode", ["lockstep", "realtime"])
def test_a_driver_whose_stop_raises_is_reported_and_the_run_still_ends(fake_host, tmp_path, mode, caplog):
    result = run_pipeline(kinematic_world.fake_pipeline(fake_host, str(tmp_path / "runs"), name="run", mode=mode,
                                                        arm="stop_raises: true", max_steps=40))
    assert result.exit_code in (ExitCode.NOT_CONVERGED, ExitCode.STAGE_FAILED)
    assert any("stop not acknowledged" in failure for failure in result.summary["stop_failures"]), result.summary
    assert any(m.startswith("could not command the arm to stop: ") and "stop not acknowledged" in m
               for m in caplog.messages), caplog.messages
    assert kinematic_world.WORLDS[-1].commands[-1][2].tolist() == ZERO  # zero was sent before the driver raised


def test_an_arm_that_cannot_connect_fails_the_run_with_its_own_error(fake_host, tmp_path, monkeypatch):
    """The exit path before the guard exists (it needs the connected arm's limits)."""
    def refuse(self, resources):
        raise DeviceError("fake_arm: no such port")

    monkeypatch.setattr(kinematic_world.FakeArm, "_connect", refuse)
    result = run_pipeline(kinematic_world.fake_pipeline(fake_host, str(tmp_path / "runs"), name="run", mode="lockstep"))
    assert result.exit_code == ExitCode.STAGE_FAILED and "no such port" in result.summary["end_reason"], result.summary


def test_a_camera_that_cannot_connect_leaves_the_connected_arm_commanded_to_zero(fake_host, tmp_path, monkeypatch):
    def refuse(self, resources):
        raise DeviceError("fake_camera: no such device")

    monkeypatch.setattr(kinematic_world.FakeCamera, "_connect", refuse)
    worlds = len(kinematic_world.WORLDS)
    result = run_pipeline(kinematic_world.fake_pipeline(fake_host, str(tmp_path / "runs"), name="run", mode="lockstep"))
    assert result.exit_code == ExitCode.STAGE_FAILED, result.summary
    assert "no such device" in result.summary["end_reason"], result.summary
    world = kinematic_world.WORLDS[-1]
    assert len(kinematic_world.WORLDS) == worlds + 1 and world.commands[-1][2].tolist() == ZERO


def test_drivers_that_fail_to_close_are_logged_by_name_and_the_other_still_closes(fake_host, tmp_path, monkeypatch,
                                                                               caplog):
    def fail(self):
        raise DeviceError("cable pulled")

    monkeypatch.setattr(kinematic_world.FakeCamera, "_close", fail)
    closed = []
    monkeypatch.setattr(kinematic_world.FakeArm, "_close", lambda self: closed.append(self.name))
    with RunSession(kinematic_world.fake_pipeline(fake_host, str(tmp_path / "runs"), mode="lockstep")) as session:
        camera_name = session.camera.name
    assert f"closing {camera_name} failed: cable pulled" in caplog.messages
    assert closed == [session.arm.name] and kinematic_world.WORLDS[-1].commands[-1][2].tolist() == ZERO


def test_the_connected_arm_is_shared_with_the_stages_that_ask_for_it(fake_host, tmp_path):
    """A simulated camera renders wherever the arm really is (hardware-in-the-loop): it finds the
    arm in the session's resources."""
    with RunSession(kinematic_world.fake_pipeline(fake_host, str(tmp_path / "runs"), mode="lockstep")) as session:
        assert session.resources.get("arm") is session.arm


def test_each_stage_gets_the_seed_its_own_generator_and_the_truth_only_when_calibrated(fake_host, tmp_path,
                                                                                       monkeypatch):
    """What RunSession.start_run hands the stages, on the way in rather than out."""
    # the fake arm as a simulator that knows the ground truth
    monkeypatch.setattr(kinematic_world.FakeArm, "ground_truth", lambda self: None, raising=False)
    monkeypatch.setattr(kinematic_world.FakeArm, "true_jacobian", lambda self, q: None, raising=False)
    pipeline = kinematic_world.fake_pipeline(fake_host, str(tmp_path / "runs"), mode="lockstep")
    with RunSession(pipeline) as session:
        assert session.truth is session.arm
        session.estimator.calibrated = True  # a calibrated baseline, like the oracle estimator
        session.start_run(11)
        for block, stage in session.stages.items():
            assert stage.context.seed == 11, block
            assert stage.context.rng.random() == seeded_rng(11, block).random(), block  # its own stream
            assert stage.context.truth is (session.arm if block == "estimator" else None), block


@pytest.mark.parametrize("signum, code", [(signal.SIGTERM, ExitCode.TERMINATED), (signal.SIGINT, ExitCode.INTERRUPTED)])
def test_a_stop_signal_during_a_run_is_a_run_aborted_with_its_exit_status_and_handlers_come_back(signum, code):
    before = signal.getsignal(signum)
    with pytest.raises(RunAborted, match=f"^stopped by {signal.Signals(signum).name}$") as caught:
        with TerminationSignals():
            os.kill(os.getpid(), signum)
            time.sleep(1.0)  # the handler runs at the next bytecode; this is not reached
    assert caught.value.exit_code == code
    assert signal.getsignal(signum) is before


def test_a_stop_signal_inside_deferred_waits_for_the_end_of_the_block():
    with pytest.raises(RunAborted, match="^stopped by SIGINT$"):
        with TerminationSignals():
            done = []
            with TerminationSignals.deferred():
                os.kill(os.getpid(), signal.SIGINT)
                time.sleep(0.05)  # the handler has run by now, and not raised
                done.append("the rest of the block")
            assert done == ["the rest of the block"]
            time.sleep(1.0)  # not reached: raised as the block ended


def test_a_signal_deferred_in_a_block_that_raised_is_not_raised_later():
    with TerminationSignals():
        with pytest.raises(ValueError):
            with TerminationSignals.deferred():
                os.kill(os.getpid(), signal.SIGTERM)
                time.sleep(0.05)
                raise ValueError("the block's own error, which stops the run anyway")
        with TerminationSignals.deferred():
            pass  # nothing pending from the block before


@pytest.mark.parametrize("mode", ["lockstep", "realtime"])
def test_a_signal_while_a_step_is_written_leaves_it_written_and_counted(fake_host, tmp_path, monkeypatch, mode):
    """Raised right after the write, inside RunRecorder.step, the signal would leave 20 rows on
    disk and a summary counting 19 (seen in CI under load)."""
    from uvs_core.runtime.recorder import RunRecorder, read_steps

    write_step = RunRecorder.step

    def step_then_signal(self, row):
        write_step(self, row)
        if self.rows == 20:
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.05)  # the handler runs here, inside the recorder

    monkeypatch.setattr(RunRecorder, "step", step_then_signal)
    result = run_pipeline(kinematic_world.fake_pipeline(fake_host, str(tmp_path / "runs"), name="run", mode=mode,
                                                        **NEVER_DONE))
    assert result.exit_code == ExitCode.INTERRUPTED and result.summary["end_reason"] == "stopped by SIGINT"
    assert result.summary["steps"] == len(read_steps(result.run_dir)) >= 20
