"""SerialArm over a fake SerialLink that records each request and answers from a script: what the
driver asks the link for (reply types and lengths, HELLO's attempts), what it does when a request
fails (stop or not), and the plausibility bounds on what an arm reports, at their edges. The
emulator tests (test_serial_arm.py) run the same driver over a pty, byte for byte."""

from __future__ import annotations

import logging

import numpy as np
import pytest

from uvs_core.errors import DeviceError
from uvs_plugins.serial_arm import driver as driver_module
from uvs_plugins.serial_arm import messages as msg
from uvs_plugins.serial_arm import protocol as proto
from uvs_plugins.serial_arm.driver import SerialArm, float32_at_most, hello_limits_problem, state_problem
from uvs_plugins.serial_arm.link import CommandRejected

INFO = msg.HelloInfo(1, 2, 0.25, np.array([-1.0, -2.0]), np.array([1.0, 2.0]), np.array([0.5, 2.0]))


class FakeLink:
    """Answers HELLO with INFO, STATE requests with a state at q = 0.1, STOP with an ACK; a
    request type in `fail` raises the exception given for it."""

    made: list[FakeLink] = []
    hello = msg.encode_hello_reply(INFO)  # the HELLO_REPLY payload

    def __init__(self, port, baudrate, timeout_s, retries):
        self.args = (port, baudrate, timeout_s, retries)
        self.requests: list[tuple] = []
        self.fail: dict[int, Exception] = {}
        self.state = msg.StateReport(7, 0, np.array([0.1, 0.1]), np.zeros(2))
        self.broken = None
        self.closed = False
        self.received_at = 100.0
        FakeLink.made.append(self)

    def describe(self):
        return f"serial arm on {self.args[0]}"

    def open(self):
        pass

    def close(self):
        self.closed = True

    def request(self, frame_type, payload, reply_type, reply_length=None, retries=None):
        self.requests.append((frame_type, reply_type, reply_length, retries))
        if frame_type in self.fail:
            raise self.fail[frame_type]
        if frame_type == proto.HELLO:
            payload = self.hello
        elif frame_type == proto.STOP:
            payload = msg.encode_ack(frame_type)
        else:
            payload = msg.encode_state(self.state)
        self.received_at += 1.0
        return proto.Frame(reply_type, 1, payload), self.received_at


@pytest.fixture
def fake_link(monkeypatch):
    FakeLink.made.clear()
    monkeypatch.setattr(driver_module, "SerialLink", FakeLink)
    return FakeLink.made


def connected(**options) -> tuple[SerialArm, FakeLink]:
    arm = SerialArm(SerialArm.Config(port="/dev/ttyFAKE", **options))
    arm.connect()
    return arm, FakeLink.made[-1]


def test_connect_sends_hello_for_the_whole_connect_timeout_and_takes_the_arms_limits(fake_link):
    arm, link = connected(timeout_s=0.1, connect_timeout_s=2.0, retries=2)
    assert link.args == ("/dev/ttyFAKE", 115200, 0.1, 2)
    assert link.requests == [(proto.HELLO, proto.HELLO_REPLY, None, 20)]  # 2 s of 0.1 s attempts
    assert arm.velocity_limits.tolist() == [0.5, 2.0] and arm.velocity_limits.dtype == np.float64
    arm, link = connected(timeout_s=0.5, connect_timeout_s=0.2, retries=3)
    assert link.requests[0][3] == 3  # never fewer than the link's own retries


def test_a_configured_speed_limit_lowers_the_arms_own(fake_link):
    arm, _ = connected(joint_velocity_limit_rad_s=1.0)
    assert arm.velocity_limits.tolist() == [0.5, 1.0]
    arm, _ = connected(joint_velocity_limit_rad_s=[0.25, 3])
    assert arm.velocity_limits.tolist() == [0.25, 2.0]


def test_state_replies_are_asked_for_at_their_exact_length_and_stamped_when_received(fake_link):
    arm, link = connected()
    state = arm.read_state()
    assert link.requests[-1] == (proto.READ_STATE, proto.STATE, 5 + 8 * 2, None)
    assert (state.timestamp, state.seq) == (link.received_at, 1)
    assert state.q.tolist() == pytest.approx([0.1, 0.1]) and arm.last_report.device_time_us == 7
    sent = arm.send_velocity(np.array([0.2, 0.0]))
    assert link.requests[-1] == (proto.SET_VELOCITY, proto.STATE, 5 + 8 * 2, None)
    assert sent.dtype == np.float64 and sent.tolist() == pytest.approx([0.2, 0.0])
    assert arm.read_state().seq == 3
    arm.stop()
    assert link.requests[-1] == (proto.STOP, proto.ACK, 1, None)


def test_a_failed_request_stops_the_arm_with_one_attempt_except_after_a_watchdog_trip(fake_link):
    arm, link = connected()
    link.fail[proto.SET_VELOCITY] = CommandRejected("rejected", msg.OUT_OF_RANGE)
    with pytest.raises(CommandRejected):
        arm.send_velocity(np.array([0.2, 0.0]))
    assert link.requests[-1] == (proto.STOP, proto.ACK, 1, 0)
    link.fail[proto.SET_VELOCITY] = CommandRejected("tripped", msg.WATCHDOG_TRIPPED)
    link.requests.clear()
    with pytest.raises(CommandRejected):
        arm.send_velocity(np.array([0.2, 0.0]))
    assert [r[0] for r in link.requests] == [proto.SET_VELOCITY]  # STOP would re-enable a tripped arm
    link.fail[proto.READ_STATE] = DeviceError("timed out")
    with pytest.raises(DeviceError):
        arm.read_state()
    assert link.requests[-1] == (proto.STOP, proto.ACK, 1, 0)


def test_a_stop_that_fails_on_close_is_logged_with_the_arms_watchdog_time(fake_link, caplog):
    arm, link = connected()
    link.fail[proto.STOP] = DeviceError("serial arm on /dev/ttyFAKE: STOP failed")
    with caplog.at_level(logging.WARNING):
        arm.close()
    assert link.closed
    assert caplog.messages == ["serial arm on /dev/ttyFAKE: STOP failed; the arm's watchdog stops it after 0.250 s "
                               "without commands"]


def test_a_state_the_arm_reports_outside_its_range_is_refused_naming_the_field(fake_link):
    arm, link = connected()
    link.state = msg.StateReport(7, 0, np.array([0.1, 2.75]), np.zeros(2))
    with pytest.raises(DeviceError) as caught:
        arm.read_state()
    assert str(caught.value) == ("serial arm on /dev/ttyFAKE: STATE reply q[1] = 2.75 rad: outside the joint's range "
                                 "[-2, 2] (CRC valid: the arm itself reports it)")


@pytest.mark.parametrize("q, q_dot, problem", [
    ([-1.5, 2.5], [0.0, 0.0], None),  # at the slack's edges: overshoot the arm may have
    ([-1.5 - 1e-9, 0.0], [0.0, 0.0], "q[0]"),
    ([0.0, 2.5 + 1e-9], [0.0, 0.0], "q[1]"),
    ([0.0, 0.0], [-6.0, 21.0], None),  # 10 x the limit + 1 rad/s
    ([0.0, 0.0], [6.0 + 1e-9, 0.0], "q_dot[0]"),
    ([0.0, 0.0], [0.0, -21.0 - 1e-9], "q_dot[1]"),
])
def test_state_plausibility_bounds_at_their_edges(q, q_dot, problem):
    found = state_problem(msg.StateReport(0, 0, np.array(q), np.array(q_dot)), INFO)
    assert (found is None) if problem is None else found.startswith(problem + " = "), found


def test_float32_at_most_keeps_float32_values_and_rounds_the_others_down():
    values = np.array([0.5, 0.1, -0.1, 2.0 ** -30])
    result = float32_at_most(values)
    assert result.dtype == np.float64
    assert result[0] == 0.5 and result[3] == 2.0 ** -30  # float32 already: unchanged
    assert np.all(result <= values) and np.all(result.astype(np.float32).astype(float) == result)
    assert result[1] == np.nextafter(np.float32(0.1), np.float32(0))  # float32(0.1) is above 0.1


def test_before_connect_the_limits_are_a_device_error_and_no_state_is_known():
    arm = SerialArm(SerialArm.Config(port="/dev/ttyFAKE"))
    assert arm.last_report is None
    with pytest.raises(DeviceError, match="velocity limits unknown before connect"):
        _ = arm.velocity_limits
    with pytest.raises(DeviceError, match="position limits unknown before connect"):
        _ = arm.position_limits


def hello_of(**changes) -> bytes:
    fields = {**INFO.__dict__, **changes}
    return msg.encode_hello_reply(msg.HelloInfo(**fields))


@pytest.mark.parametrize("hello, options, says", [
    (b"\x01\x02", {}, "serial arm on /dev/ttyFAKE: malformed HELLO_REPLY (HELLO_REPLY payload has 2 bytes, "
                      "expected at least 4)"),
    (hello_of(version=2), {}, "serial arm on /dev/ttyFAKE speaks protocol version 2; this driver speaks 1"),
    (hello_of(), {"n_joints": 3}, "serial arm on /dev/ttyFAKE reports 2 joints, the config says n_joints=3"),
    (hello_of(), {"joint_velocity_limit_rad_s": [1.0, 1.0, 1.0]},
     "serial arm on /dev/ttyFAKE reports 2 joints, joint_velocity_limit_rad_s has 3 entries"),
    (hello_of(v_max=np.array([0.5, 0.0])), {},
     "serial arm on /dev/ttyFAKE: HELLO_REPLY v_max[1] = 0.0: not in (0, 100] rad/s; refusing to drive an arm "
     "whose limits make no sense"),
])
def test_a_hello_reply_the_driver_cannot_use_fails_connect_saying_why_and_releases_the_port(
        fake_link, monkeypatch, hello, options, says):
    monkeypatch.setattr(FakeLink, "hello", hello)
    arm = SerialArm(SerialArm.Config(port="/dev/ttyFAKE", **options))
    with pytest.raises(DeviceError) as caught:
        arm.connect()
    assert str(caught.value) == says
    assert FakeLink.made[-1].closed


@pytest.mark.parametrize("q_min, q_max, v_max, problem", [
    ([-1.0, -1000.0], [1.0, 1000.0], [0.5, 100.0], None),  # at the bounds: still an arm
    ([-np.inf, 0.0], [np.inf, 1.0], [0.5, 1.0], None),  # a continuous joint
    ([0.0, 0.0], [1.0, 0.0], [0.5, 1.0], "q_min[1] = 0.0, q_max[1] = 0.0: not a range"),
    ([0.0, np.nan], [1.0, 1.0], [0.5, 1.0], "q_min[1] = nan, q_max[1] = 1.0: not a range"),
    ([0.0, 0.0], [1.0, np.nan], [0.5, 1.0], "q_min[1] = 0.0, q_max[1] = nan: not a range"),
    ([0.0, -1000.5], [1.0, 1.0], [0.5, 1.0], "q_min[1] = -1000.5, q_max[1] = 1.0: beyond +-1000 rad"),
    ([0.0, 0.0], [1.0, 1.0], [0.5, 100.5], "v_max[1] = 100.5: not in (0, 100] rad/s"),
    ([0.0, 0.0], [1.0, 1.0], [np.inf, 1.0], "v_max[0] = inf: not in (0, 100] rad/s"),
])
def test_hello_limit_bounds_at_their_edges(q_min, q_max, v_max, problem):
    info = msg.HelloInfo(1, 2, 0.25, np.array(q_min), np.array(q_max), np.array(v_max))
    assert hello_limits_problem(info) == problem
