"""ArmPort, the realtime threads' one way to the arm: every call passes, the joint states it
reads go into the history, a command the driver changed is counted, and after halt() the arm has
been told to stop and nothing starts it again, even when stopping fails."""

import threading

import numpy as np
import pytest

from uvs_core.errors import DeviceError
from uvs_core.records import JointState
from uvs_core.runtime.arm_port import ArmPort
from uvs_core.runtime.joint_history import JointHistory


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


def test_commands_pass_through_and_the_ones_the_driver_changed_are_counted():
    arm = RecordingArm(limit=1.0)
    port = ArmPort(arm, JointHistory())  # type: ignore[arg-type]
    np.testing.assert_array_equal(port.send_velocity(np.array([0.5, -0.5])), [0.5, -0.5])
    np.testing.assert_array_equal(port.send_velocity(np.array([2.0, 0.0])), [1.0, 0.0])
    np.testing.assert_array_equal(port.send_velocity(np.array([0.0, -3.0])), [0.0, -1.0])
    assert port.driver_clamped == 2
    assert arm.calls == [("send", [0.5, -0.5]), ("send", [2.0, 0.0]), ("send", [0.0, -3.0])]


def test_the_states_read_go_into_the_history():
    history = JointHistory()
    port = ArmPort(RecordingArm(), history)  # type: ignore[arg-type]
    first, second = port.read_state(), port.read_state()
    assert len(history) == 2 and second.seq == first.seq + 1
    np.testing.assert_array_equal(history.state_at(second.timestamp).q, second.q)


def test_after_halt_the_arm_was_stopped_and_no_command_reaches_it():
    arm = RecordingArm()
    port = ArmPort(arm, JointHistory())  # type: ignore[arg-type]
    port.send_velocity(np.array([0.3, 0.3]))
    port.halt()
    assert port.send_velocity(np.array([0.3, 0.3])) is None
    assert port.send_velocity(np.array([0.1, 0.1])) is None
    assert arm.calls == [("send", [0.3, 0.3]), "stop"] and port.dropped_after_halt == 2
    assert port.halt_failures == []


def test_a_halt_whose_stop_fails_never_raises_keeps_the_failure_and_still_drops_commands(caplog):
    arm = RecordingArm(stop_error=DeviceError("serial arm: port gone"))
    port = ArmPort(arm, JointHistory())  # type: ignore[arg-type]
    port.halt()
    assert port.halt_failures == ["serial arm: port gone"]
    assert port.send_velocity(np.array([0.3, 0.3])) is None and arm.calls == ["stop"]
    assert "could not command the arm to stop: serial arm: port gone" in caplog.text


@pytest.mark.parametrize("threads", [4])
def test_calls_from_several_threads_reach_the_driver_one_at_a_time(threads):
    arm = RecordingArm()
    port = ArmPort(arm, JointHistory(capacity=10_000))  # type: ignore[arg-type]
    errors = []

    def hammer():
        try:
            for _ in range(200):
                port.send_velocity(np.array([0.1, 0.1]))
                port.read_state()
        except AssertionError as exc:
            errors.append(exc)

    workers = [threading.Thread(target=hammer) for _ in range(threads)]
    for worker in workers:
        worker.start()
    for worker in workers:
        worker.join()
    assert errors == [] and len(arm.calls) == threads * 400
