"""The emulated arm controller without any I/O: dynamics, limits, watchdog, answers, faults."""

import numpy as np
import pytest

from uvs_plugins.serial_arm import messages as msg
from uvs_plugins.serial_arm import protocol as proto
from uvs_plugins.serial_arm.arm_model import ArmSpec, EmulatedArm
from uvs_plugins.serial_arm.faults import FaultInjector, Faults

SPEC = ArmSpec(n_joints=2, position_limit_rad=1.0, velocity_limit_rad_s=0.5, time_constant_s=0.1, watchdog_s=0.2)


def ask(arm, frame_type, payload=b"", now=0.0, seq=9):
    (reply,) = proto.FrameParser().feed(arm.handle(proto.Frame(frame_type, seq, payload), now))
    assert reply.seq == seq
    return reply


def nack_code(reply):
    assert reply.type == proto.NACK
    return msg.decode_nack(reply.payload)[1]


def velocity(*values):
    return msg.encode_velocity(np.array(values))


@pytest.fixture
def arm():
    arm = EmulatedArm(SPEC, now=0.0)
    assert ask(arm, proto.HELLO, msg.encode_hello()).type == proto.HELLO_REPLY
    return arm


def test_velocity_follows_the_command_with_a_first_order_lag(arm):
    ask(arm, proto.SET_VELOCITY, velocity(0.4, -0.2))
    arm.advance(SPEC.time_constant_s)
    np.testing.assert_allclose(arm.q_dot, np.array([0.4, -0.2]) * (1 - np.exp(-1)), rtol=1e-6)
    # q is the integral of q_dot: target * (t - tau * (1 - e^(-t/tau))).
    np.testing.assert_allclose(arm.q, np.array([0.4, -0.2]) * 0.1 * np.exp(-1), rtol=1e-6)


def test_joints_stop_at_their_position_limits(arm):
    ask(arm, proto.SET_VELOCITY, velocity(0.5, 0.0))
    for step in range(1, 40):
        ask(arm, proto.HEARTBEAT, now=0.1 * step)  # keep the watchdog fed
    report = msg.decode_state(ask(arm, proto.READ_STATE, now=4.0).payload, 2)
    assert report.q[0] == pytest.approx(1.0) and report.q_dot[0] == 0.0
    assert report.flags & msg.FLAG_AT_POSITION_LIMIT


def test_watchdog_trips_after_its_period_of_silence_and_latches(arm):
    ask(arm, proto.SET_VELOCITY, velocity(0.3, 0.3), now=1.0)
    arm.advance(1.0 + 0.19)
    assert arm.watchdog_trips == 0
    arm.advance(1.0 + 0.2)
    assert arm.watchdog_trips == 1 and arm.tripped
    np.testing.assert_array_equal(arm.target, [0, 0])
    assert nack_code(ask(arm, proto.SET_VELOCITY, velocity(0.1, 0.1), now=1.3)) == msg.WATCHDOG_TRIPPED
    report = msg.decode_state(ask(arm, proto.READ_STATE, now=1.4).payload, 2)
    assert report.watchdog_tripped
    assert ask(arm, proto.STOP, now=1.5).type == proto.ACK
    assert ask(arm, proto.SET_VELOCITY, velocity(0.1, 0.1), now=1.6).type == proto.STATE


def test_watchdog_is_fed_by_any_valid_frame_and_idle_arms_never_trip(arm):
    ask(arm, proto.SET_VELOCITY, velocity(0.1, 0.1), now=0.0)
    for step in range(1, 20):
        ask(arm, proto.READ_STATE, now=0.15 * step)
    assert arm.watchdog_trips == 0
    ask(arm, proto.STOP, now=3.0)
    arm.advance(100.0)
    assert arm.watchdog_trips == 0


def test_requests_are_refused_with_the_right_error_codes():
    arm = EmulatedArm(SPEC, now=0.0)
    assert nack_code(ask(arm, proto.SET_VELOCITY, velocity(0.1, 0.1))) == msg.NOT_READY
    assert nack_code(ask(arm, proto.HELLO, msg.encode_hello(2))) == msg.UNSUPPORTED_VERSION
    ask(arm, proto.HELLO, msg.encode_hello())
    assert nack_code(ask(arm, proto.SET_VELOCITY, velocity(0.6, 0.0))) == msg.OUT_OF_RANGE
    assert nack_code(ask(arm, proto.SET_VELOCITY, velocity(float("nan"), 0.0))) == msg.OUT_OF_RANGE
    assert nack_code(ask(arm, proto.SET_VELOCITY, velocity(0.1))) == msg.BAD_LENGTH
    assert nack_code(ask(arm, proto.READ_STATE, b"x")) == msg.BAD_LENGTH
    assert nack_code(ask(arm, 0x42)) == msg.UNKNOWN_TYPE
    np.testing.assert_array_equal(arm.target, [0, 0])  # nothing refused was obeyed
    crc_nack = proto.FrameParser().feed(arm.handle(proto.FrameError("crc", 0x02, 77), 0.0))[0]
    assert (crc_nack.seq, msg.decode_nack(crc_nack.payload)) == (77, (0x02, msg.BAD_CRC))


def test_the_arm_powers_on_at_its_initial_joints_and_keeps_them_across_hello():
    spec = ArmSpec(n_joints=2, position_limit_rad=1.0, initial_joints_rad=(-0.5, 0.75))
    arm = EmulatedArm(spec, now=0.0)
    ask(arm, proto.HELLO, msg.encode_hello())
    report = msg.decode_state(ask(arm, proto.READ_STATE, now=1.0).payload, 2)
    np.testing.assert_allclose(report.q, [-0.5, 0.75], rtol=1e-7)
    np.testing.assert_array_equal(report.q_dot, [0, 0])


def test_initial_joints_must_match_the_joint_count_and_limits():
    with pytest.raises(ValueError, match="expected 2 values"):
        ArmSpec(n_joints=2, initial_joints_rad=(0.1,))
    with pytest.raises(ValueError, match="outside the position limits"):
        ArmSpec(n_joints=2, position_limit_rad=1.0, initial_joints_rad=(0.1, 1.5))


def test_fault_injector_corrupts_every_frame_at_probability_one_and_counts_it():
    injector = FaultInjector(Faults(corrupt_p=1.0, seed=3))
    frame = proto.encode_frame(proto.STATE, 1, bytes(21))
    for _ in range(100):
        damaged = injector.damage(frame)
        assert damaged[:2] == proto.SOF and damaged != frame
        assert sum(bin(a ^ b).count("1") for a, b in zip(damaged, frame, strict=True)) == 1
    assert injector.replies_corrupted == 100
    dropper = FaultInjector(Faults(drop_p=0.5, seed=3))
    assert len(dropper.damage(frame)) + dropper.bytes_dropped == len(frame)
    with pytest.raises(ValueError, match="probability"):
        Faults(corrupt_p=1.5)
