"""ArmCommands, the one command path: every command passes the guard, a command the driver
changed is counted, a command limited before a stop is limited again from rest, after halt() the
arm has been told to stop and nothing starts it again (even when stopping fails), calls from
several threads reach the driver one at a time, and in a whole run (both schedules) no send or
stop reaches the driver by any other way."""

import inspect
import threading
from pathlib import Path

import numpy as np
import pytest
import realtime_fakes

from uvs_core.errors import DeviceError
from uvs_core.records import JointState
from uvs_core.runtime import commands as command_path
from uvs_core.runtime.commands import ArmCommands
from uvs_core.runtime.runner import run_pipeline
from uvs_core.runtime.safety import CommandGuard
from uvs_core.testing import kinematic_world
from uvs_core.testing.kinematic_world import WORLDS, fake_pipeline


class RecordingArm:
    """Not thread-safe on purpose: two calls at once would be an error."""

    is_connected = True

    def __init__(self, limit=1.0, stop_error=None):
        self.limit, self.stop_error = limit, stop_error
        self.calls, self._busy, self._reads = [], threading.Lock(), 0

    def _enter(self, call):
        if not self._busy.acquire(blocking=False):
            raise AssertionError("two calls at once")
        self.calls.append(call)

    def read_state(self):
        self._enter("read")
        try:
            self._reads += 1
            return JointState(np.full(2, 0.1 * self._reads), np.zeros(2), 0.01 * self._reads, self._reads)
        finally:
            self._busy.release()

    def send_velocity(self, u):
        self._enter(("send", list(u)))
        try:
            return np.clip(u, -self.limit, self.limit)
        finally:
            self._busy.release()

    def stop(self):
        self._enter("stop")
        self._busy.release()
        if self.stop_error:
            raise self.stop_error


def commands_for(arm, a_max=None, v_max=1.0) -> ArmCommands:
    guard = CommandGuard(np.full(2, v_max), np.array([[-10.0, 10.0]] * 2), 0.02, 0.0, a_max)
    return ArmCommands(arm, guard)  # type: ignore[arg-type]


def test_commands_pass_the_guard_and_the_ones_the_driver_changed_are_counted():
    arm = RecordingArm(limit=0.4)
    commands = commands_for(arm)
    q = np.zeros(2)
    np.testing.assert_array_equal(commands.send(np.array([0.3, -0.3]), q), [0.3, -0.3])
    np.testing.assert_array_equal(commands.send(np.array([2.0, 0.0]), q), [0.4, 0.0])  # guard: 1.0; driver: 0.4
    assert commands.counts.driver_clamped == 1 and commands.guard.counts.velocity == 1
    assert arm.calls == [("send", [0.3, -0.3]), ("send", [1.0, 0.0])]


def test_a_safety_zero_is_sent_at_once_and_the_next_command_ramps_from_rest():
    arm = RecordingArm()
    commands = commands_for(arm, a_max=10.0)  # 0.2 rad/s per period
    q = np.zeros(2)
    for _ in range(4):
        commands.send(np.array([1.0, 1.0]), q)
    assert arm.calls[-1] == ("send", [0.8, 0.8])
    np.testing.assert_array_equal(commands.forward(commands.safety_zero("features lost")), [0.0, 0.0])
    np.testing.assert_allclose(commands.send(np.array([1.0, 1.0]), q), [0.2, 0.2])
    assert commands.counts.safety_zeros == 1


def test_a_command_ramped_from_a_superseded_one_is_limited_again_from_the_one_sent():
    """The realtime relay forwards only the newest command: the controller limited two, each
    ramped from the one before; the arm gets only the second, which must not make the step of
    two. The ones limited after it ramp on from what was really sent."""
    arm = RecordingArm()
    commands = commands_for(arm, a_max=10.0)  # 0.2 rad/s a period
    q = np.zeros(2)
    commands.limit(np.array([1.0, 1.0]), q)  # 0.2, never forwarded
    newer = commands.limit(np.array([1.0, -1.0]), q)  # ramped from the 0.2 it supersedes
    queued = commands.limit(np.array([1.0, -1.0]), q)  # limited before newer was forwarded
    np.testing.assert_allclose(commands.forward(newer), [0.2, -0.2])
    np.testing.assert_allclose(commands.forward(queued), [0.4, -0.4])
    assert commands.counts.relimited_after_superseded == 2 and commands.counts.relimited_after_stop == 0
    np.testing.assert_allclose(commands.send(np.array([1.0, -1.0]), q), [0.6, -0.6])  # in step again
    assert commands.counts.relimited_after_superseded == 2
    received = commands.take_received()
    assert [entry.get("relimited_after_superseded") for entry in received] == [True, True, None]


def test_a_command_limited_before_a_stop_is_limited_again_from_rest_when_forwarded():
    """The realtime race: the controller thread limited a command from the speed before, then
    the arm thread's watchdog stopped the arm; the command must not jump back to that speed."""
    arm = RecordingArm()
    commands = commands_for(arm, a_max=10.0)
    q = np.zeros(2)
    for _ in range(4):
        commands.send(np.array([1.0, 1.0]), q)
    late = commands.limit(np.array([1.0, 1.0]), q)  # limited from 0.8: 1.0
    commands.forward(commands.safety_zero("watchdog: no command for 70 ms"))
    np.testing.assert_allclose(commands.forward(late), [0.2, 0.2])
    assert commands.counts.relimited_after_stop == 1
    np.testing.assert_allclose(commands.send(np.array([1.0, 1.0]), q), [0.4, 0.4])  # and on from there


def test_after_halt_the_arm_was_stopped_and_no_command_reaches_it():
    arm = RecordingArm()
    commands = commands_for(arm)
    commands.send(np.array([0.3, 0.3]), np.zeros(2))
    commands.halt()
    assert commands.halted and commands.at_rest
    assert commands.send(np.array([0.3, 0.3]), np.zeros(2)) is None
    assert commands.forward(commands.safety_zero("late")) is None
    assert arm.calls == [("send", [0.3, 0.3]), "stop"] and commands.counts.dropped_after_halt == 2
    assert commands.halt_failures == []


def test_a_halt_whose_stop_fails_never_raises_keeps_the_failure_and_still_drops_commands(caplog):
    arm = RecordingArm(stop_error=DeviceError("serial arm: port gone"))
    failures: list[str] = []
    commands = ArmCommands(arm, CommandGuard(np.ones(2), np.array([[-1.0, 1.0]] * 2), 0.02), failures)  # type: ignore
    commands.halt()
    assert failures == ["serial arm: port gone"] and commands.halt_failures is failures
    assert commands.send(np.array([0.3, 0.3]), np.zeros(2)) is None and arm.calls == ["stop"]
    assert "could not command the arm to stop: serial arm: port gone" in caplog.text


def test_a_stop_while_running_raises_when_the_driver_fails_and_the_guard_is_at_rest():
    arm = RecordingArm(stop_error=DeviceError("serial arm: no reply"))
    commands = commands_for(arm)
    commands.send(np.array([0.3, 0.3]), np.zeros(2))
    with pytest.raises(DeviceError, match="no reply"):
        commands.stop()
    assert not commands.halted


@pytest.mark.parametrize("threads", [4])
def test_calls_from_several_threads_reach_the_driver_one_at_a_time(threads):
    arm = RecordingArm()
    commands = commands_for(arm)
    errors = []

    def hammer():
        try:
            for _ in range(200):
                commands.forward(commands.limit(np.array([0.1, 0.1]), np.zeros(2)))
                commands.read_state()
        except AssertionError as exc:
            errors.append(exc)

    workers = [threading.Thread(target=hammer) for _ in range(threads)]
    for worker in workers:
        worker.start()
    for worker in workers:
        worker.join()
    assert errors == [] and len(arm.calls) == threads * 400


class OnlyThroughTheCommandPath:
    """Wraps the fake arm's send_velocity and stop: a call that does not come from
    runtime/commands.py (directly, or through the driver's own methods) fails the test."""

    def __init__(self, monkeypatch):
        self.calls: list[str] = []
        self.strays: list[str] = []
        arm = kinematic_world.FakeArm
        for name in ("send_velocity", "stop"):
            monkeypatch.setattr(arm, name, self._spy(name, getattr(arm, name)))

    def _spy(self, name, method):
        allowed = {Path(command_path.__file__).resolve()}
        own = {Path(kinematic_world.__file__).resolve(), Path(inspect.getfile(ArmCommands)).parent.parent / "stages.py",
               Path(__file__).resolve()}  # the driver's own methods, and this spy around them

        def spied(arm, *args, **kwargs):
            caller = next(Path(frame.filename).resolve() for frame in inspect.stack()[1:]
                          if Path(frame.filename).resolve() not in own)
            self.calls.append(name)
            if caller not in allowed:
                self.strays.append(f"{name} from {caller}")
            return method(arm, *args, **kwargs)
        return spied


@pytest.mark.parametrize("mode", ["lockstep", "realtime"])
@pytest.mark.parametrize("controller", [
    "type: failing_proportional, gain: 3.0, fail_at_step: 20, failure: freeze, freeze_steps: 60",  # a re-probe
    "type: failing_proportional, gain: 3.0, fail_at_step: 30"])  # an error
def test_every_send_and_stop_of_a_run_goes_through_the_command_path(uvs_host, tmp_path, monkeypatch, mode, controller):
    uvs_host.register(realtime_fakes, "realtime_fakes")
    spy = OnlyThroughTheCommandPath(monkeypatch)
    result = run_pipeline(fake_pipeline(uvs_host, tmp_path, mode=mode, controller=controller, max_steps=300,
                                        schedule="reprobe_on_stall: true, stall_window_s: 0.5"))
    assert result.exit_code in (0, 4), result.summary["end_reason"]
    assert result.exit_code == 4 or result.summary["reprobes"]
    assert "send_velocity" in spy.calls and "stop" in spy.calls
    assert spy.strays == []
    assert np.all(WORLDS[-1].commands[-1][2] == 0)


def test_every_zero_for_safety_is_counted_and_logged_with_its_cause_and_reason():
    arm = RecordingArm()
    commands = commands_for(arm)
    commands.forward(commands.safety_zero("features lost: dot 2"))
    commands.forward(commands.safety_zero("no command for 70 ms", cause="watchdog"))
    assert commands.counts.safety_zeros == 2
    received = commands.take_received()
    assert [(c["cause"], c["reason"]) for c in received] == [("safety_zero", "features lost: dot 2"),
                                                              ("watchdog", "no command for 70 ms")]
    assert commands.take_received() == []  # taken once


def test_a_zero_for_safety_made_stale_by_a_stop_is_still_a_zero_and_no_bad_command():
    arm = RecordingArm()
    commands = commands_for(arm, a_max=10.0)
    zero = commands.safety_zero("features lost")
    commands.stop()  # a newer epoch: the zero is limited again when forwarded
    np.testing.assert_array_equal(commands.forward(zero), [0.0, 0.0])
    assert commands.counts.relimited_after_stop == 1 and commands.guard.counts.not_finite == 0
    received = commands.take_received()
    assert [c["cause"] for c in received] == ["stop", "safety_zero"]
    np.testing.assert_array_equal(received[0]["u"], [0.0, 0.0])  # a stop is a zero for every joint


def test_a_stale_zero_for_safety_is_still_a_zero_without_an_acceleration_limit():
    """Limited again at the positions it carries: without a_max nothing but those positions
    bounds the room to the limits, so they must be numbers (a zero's q of None gave NaN)."""
    arm = RecordingArm()
    commands = commands_for(arm, a_max=None)
    zero = commands.safety_zero("features lost")
    commands.stop()
    np.testing.assert_array_equal(commands.forward(zero), [0.0, 0.0])
    assert commands.guard.counts.not_finite == 0


def test_the_commands_received_are_stamped_with_the_runs_clock():
    arm = RecordingArm()
    commands = commands_for(arm)
    commands.send(np.array([0.1, 0.1]), np.zeros(2))  # before a clock: no time
    clock = iter([1.5, 2.5])
    commands.stamp_with(lambda: next(clock))
    commands.send_at_present(np.array([0.2, 0.2]), "probe")
    commands.halt()
    received = commands.take_received()
    assert [(c["t"], c["cause"]) for c in received] == [(None, "control"), (1.5, "probe"), (2.5, "halt")]
    np.testing.assert_array_equal(received[1]["u"], [0.2, 0.2])
    assert all(set(c) == {"t", "u", "cause"} for c in received)  # no reason, nothing limited again


def test_a_halt_never_raises_when_the_runs_clock_cannot_tell_the_time():
    arm = RecordingArm()
    commands = commands_for(arm)

    def failed_simulator():
        raise DeviceError("sapien_arm: realtime physics thread failed")
    commands.stamp_with(failed_simulator)
    commands.halt()  # an exit path: it must not raise
    assert arm.calls == ["stop"] and commands.halted
    [halt] = commands.take_received()
    assert halt["t"] is None and halt["cause"] == "halt"
    np.testing.assert_array_equal(halt["u"], [0.0, 0.0])


def test_after_a_zero_for_safety_the_guard_starts_from_rest_even_if_a_late_command_went_before_it():
    """The relay forwards a command limited before the zero (relimited from rest), then the zero:
    the arm was told zero last, so the next command ramps from zero, not from the late one."""
    arm = RecordingArm()
    commands = commands_for(arm, a_max=10.0)
    q = np.zeros(2)
    for _ in range(4):
        commands.send(np.array([1.0, 1.0]), q)
    late = commands.limit(np.array([1.0, 1.0]), q)
    zero = commands.safety_zero("features lost")
    commands.forward(late)  # relimited from rest: 0.2
    commands.forward(zero)
    assert arm.calls[-1] == ("send", [0.0, 0.0]) and commands.at_rest
    np.testing.assert_allclose(commands.send(np.array([1.0, 1.0]), q), [0.2, 0.2])
