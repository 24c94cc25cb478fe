"""SerialArm against the arm emulator: real pyserial I/O through a pseudo-terminal."""

import os
import re
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest
import serial
from pydantic import ValidationError

from uvs_core.errors import DependencyNotInstalled, DeviceError
from uvs_core.host import PluginHost
from uvs_core.testing.conformance import check_arm_driver, check_stage_class
from uvs_plugins.serial_arm import SerialArm
from uvs_plugins.serial_arm import messages as msg
from uvs_plugins.serial_arm import protocol as proto
from uvs_plugins.serial_arm.arm_model import ArmSpec
from uvs_plugins.serial_arm.emulator import ArmEmulator
from uvs_plugins.serial_arm.faults import Faults
from uvs_plugins.serial_arm.link import CommandRejected

# A watchdog period long enough that a loaded test machine does not trip it by accident.
SPEC = ArmSpec(n_joints=6, velocity_limit_rad_s=1.0, watchdog_s=0.5)


@pytest.fixture
def emulator_factory():
    started = []

    def start(spec=SPEC, faults=Faults(seed=0)):
        started.append(ArmEmulator(spec, faults).start())
        return started[-1]

    yield start
    for emulator in started:
        emulator.stop()


@pytest.fixture
def emulator(emulator_factory):
    return emulator_factory()


def connect(emulator, **options):
    arm = SerialArm.from_options(port=emulator.port, **options)
    arm.connect()
    return arm


def stops(emulator) -> int:
    return emulator.counters().requests_by_type.get("STOP", 0)


def test_connect_reads_the_arm_description(emulator):
    with connect(emulator, n_joints=6, joint_velocity_limit_rad_s=[0.5, 2, 2, 2, 2, 0.1]) as arm:
        assert arm.n_joints == 6
        assert arm.device_info.watchdog_s == pytest.approx(0.5)
        np.testing.assert_allclose(arm.velocity_limits, [0.5, 1, 1, 1, 1, 0.1])  # min(config, arm)


def test_velocity_command_round_trip_moves_the_arm(emulator):
    with connect(emulator) as arm:
        before = time.monotonic()
        u = np.array([0.2, -0.1, 0, 0, 0, 0.05])
        np.testing.assert_allclose(arm.send_velocity(u), u, rtol=1e-6)
        np.testing.assert_allclose(emulator.commanded_velocity(), u, rtol=1e-6)
        time.sleep(0.05)
        first = arm.read_state()
        second = arm.read_state()
        assert before < first.timestamp < second.timestamp <= time.monotonic()  # stamped on receipt
        assert second.seq == first.seq + 1
        assert first.q[0] > 0 > first.q[1] and first.q_dot[0] > 0
        truth = emulator.joint_state()  # what the arm itself holds, a moment later
        np.testing.assert_allclose(second.q, truth.q, atol=2e-3)
        assert arm.last_report.device_time_us > 0


def test_calls_from_two_threads_are_serialised(emulator):
    # The realtime schedule's arm thread commands the arm while a sapien_mirror_camera reads its
    # state from the feature thread: each request must get its own reply.
    errors = []

    def hammer(call):
        try:
            for _ in range(60):
                call()
        except Exception as exc:  # noqa: BLE001 - reported below
            errors.append(exc)

    with connect(emulator) as arm:
        threads = [threading.Thread(target=hammer, args=(arm.read_state,)),
                   threading.Thread(target=hammer, args=(lambda: arm.send_velocity(np.full(6, 0.01)),))]
        for thread in threads:
            thread.start()
        for thread in threads:
            thread.join()
        link, _ = arm.link_stats
    assert errors == []
    assert (link.retries, link.timeouts, link.stale_replies) == (0, 0, 0)
    assert emulator.counters().requests_by_type["READ_STATE"] == 60


def test_commands_are_clamped_keeping_their_direction(emulator):
    with connect(emulator, joint_velocity_limit_rad_s=0.5) as arm:
        sent = arm.send_velocity([2.0, -1.0, 0.5, 0, 0, 0])
        np.testing.assert_allclose(sent, [0.5, -0.25, 0.125, 0, 0, 0], rtol=1e-6)
        np.testing.assert_allclose(emulator.commanded_velocity(), sent)
        sent = arm.send_velocity([0.1, 0, 0, 0, 0, 0])  # within limits: unchanged
        np.testing.assert_allclose(sent, [0.1, 0, 0, 0, 0, 0], rtol=1e-6)


def test_invalid_commands_raise_value_error_and_stop_the_arm(emulator, caplog):
    with connect(emulator) as arm:
        arm.send_velocity(np.full(6, 0.3))
        with pytest.raises(ValueError, match=rf"serial arm on {emulator.port}: velocity command.* "
                                             r"expected shape \(6,\), got \(3,\)"):
            arm.send_velocity([1, 2, 3])
        np.testing.assert_array_equal(emulator.commanded_velocity(), np.zeros(6))
        assert stops(emulator) == 1
        with pytest.raises(ValueError, match="non-finite"):
            arm.send_velocity([0, 0, np.nan, 0, 0, 0])
    assert not caplog.records  # the stops were acknowledged: nothing to warn about


def test_the_stop_after_an_invalid_command_is_tried_once_and_its_failure_logged(emulator, caplog):
    with connect(emulator, timeout_s=0.05, retries=2) as arm:
        emulator.mute_replies = True
        with pytest.raises(ValueError, match="expected shape"):  # the caller's error, not the stop's
            arm.send_velocity([1, 2, 3])
        assert stops(emulator) == 1  # one attempt: the error is reported anyway
        emulator.mute_replies = False
    [warning] = [r for r in caplog.records if r.levelname == "WARNING"]
    assert re.fullmatch(rf"serial arm on {emulator.port}: STOP failed after 1 attempt\(s\), last problem: "
                        r"no reply .* \(while stopping after an error\)", warning.getMessage())


def test_an_invalid_command_before_connect_or_after_an_unplug_is_still_a_value_error(emulator, caplog):
    with pytest.raises(ValueError, match="expected shape"):
        SerialArm.from_options(port=emulator.port, n_joints=6).send_velocity([1, 2, 3])
    arm = connect(emulator)
    emulator.disconnect()
    with pytest.raises(DeviceError):
        arm.send_velocity(np.full(6, 0.1))
    with pytest.raises(ValueError, match="expected shape"):
        arm.send_velocity([1, 2, 3])
    arm.close()
    assert not [r for r in caplog.records if "while stopping" in r.getMessage()]  # no stop tried on a dead port


def test_commands_are_sent_and_returned_as_the_float32_the_arm_receives(emulator):
    with connect(emulator) as arm:
        sent = arm.send_velocity([0.1, -0.2, 0.3, 0, 0, 1 / 3])
        np.testing.assert_array_equal(sent, np.float32([0.1, -0.2, 0.3, 0, 0, 1 / 3]))
        np.testing.assert_array_equal(sent, emulator.commanded_velocity())


def test_joint_count_mismatch_is_a_device_error_and_releases_the_port(emulator):
    with pytest.raises(DeviceError, match=f"{emulator.port} reports 6 joints, the config says n_joints=7"):
        connect(emulator, n_joints=7)
    connect(emulator).close()  # the port was released: it can be opened again


def test_watchdog_trips_when_commands_stop_and_not_while_they_flow(emulator_factory):
    emulator = emulator_factory(ArmSpec(n_joints=6, watchdog_s=0.2))
    with connect(emulator) as arm:
        for _ in range(40):  # 0.8 s of commands at 50 Hz, four watchdog periods
            arm.send_velocity(np.full(6, 0.2))
            time.sleep(0.02)
        assert emulator.counters().watchdog_trips == 0
        time.sleep(0.35)
        counters = emulator.counters()
        assert counters.watchdog_trips == 1
        assert 0.2 <= counters.last_trip_after_s < 0.3  # noticed late only on a loaded machine
        np.testing.assert_array_equal(emulator.commanded_velocity(), np.zeros(6))
        assert arm.read_state().q_dot[0] < 0.05  # decayed with the arm's 50 ms time constant
        assert arm.last_report.watchdog_tripped
        with pytest.raises(CommandRejected, match="watchdog tripped") as rejected:
            arm.send_velocity(np.full(6, 0.2))
        assert rejected.value.code == msg.WATCHDOG_TRIPPED
        arm.stop()  # re-enables motion
        arm.send_velocity(np.full(6, 0.2))


def test_garbage_and_partial_frames_are_skipped_and_counted(emulator):
    with connect(emulator) as arm:
        emulator.inject(b"\x00\x13garbage\xa5")
        arm.read_state()
        # A partial frame: the reply that follows completes it, its CRC fails, and the parser
        # finds the reply inside it, with no retry needed.
        emulator.inject(proto.encode_frame(proto.STATE, 200, bytes(53))[:20])
        arm.read_state()
        stats, parsed = arm.link_stats
        assert parsed.bytes_discarded >= 9 and parsed.crc_errors == 1 and stats.retries == 0


def test_a_partial_frame_claiming_more_than_ever_comes_is_abandoned_at_the_timeout(emulator):
    with connect(emulator, timeout_s=0.2) as arm:
        emulator.inject(b"\xa5\x5a\xc4\x82\x00")  # claims 196 payload bytes: swallows three replies
        start = time.monotonic()
        state = arm.read_state()
        assert time.monotonic() - start >= 0.2  # found when the timeout gave up on the partial frame
        assert state.timestamp - start < 0.1  # but stamped when its bytes arrived
        stats, parsed = arm.link_stats
        assert parsed.truncated == 1 and stats.retries == 0 and stats.timeouts == 0


def test_every_corrupted_reply_is_detected_and_commands_still_get_through(emulator_factory):
    emulator = emulator_factory(faults=Faults(corrupt_p=0.1, seed=11))
    with connect(emulator, retries=5) as arm:
        for i in range(300):
            arm.send_velocity(np.full(6, 0.001 * (i % 7)))
        _, parsed = arm.link_stats
        injected = emulator.counters().replies_corrupted
        detected = parsed.crc_errors + parsed.length_errors + parsed.truncated
        assert injected > 10
        # Each injected fault is seen once; a rescan after one may, rarely (~1 in 1000), meet an
        # A5 5A inside the damaged frame's payload and reject that false start too.
        assert injected <= detected <= injected + 2


def test_replies_that_are_always_corrupted_give_a_device_error(emulator_factory):
    emulator = emulator_factory()
    with connect(emulator, timeout_s=0.05) as arm:
        emulator.faults = Faults(corrupt_p=1.0, seed=1)
        with pytest.raises(DeviceError, match=f"{emulator.port}: READ_STATE failed after 3 attempt"):
            arm.read_state()


def test_dropped_bytes_are_survived_by_retrying(emulator_factory):
    # 0.2 % of bytes lost: about one reply in nine loses one, and then waits out a timeout.
    emulator = emulator_factory(faults=Faults(drop_p=0.002, seed=5))
    with connect(emulator, timeout_s=0.02, retries=5) as arm:
        for _ in range(100):
            arm.read_state()
        stats, _ = arm.link_stats
    assert emulator.counters().bytes_dropped > 0 and stats.retries > 0


def test_slow_replies_are_waited_for_and_late_ones_dropped(emulator_factory):
    emulator = emulator_factory(faults=Faults(delay_s=0.02))
    with connect(emulator, timeout_s=0.04, retries=3) as arm:
        start = time.monotonic()
        arm.read_state()
        assert time.monotonic() - start >= 0.02
        # Every reply now comes after its attempt gave up, while a later one waits.
        emulator.faults = Faults(delay_s=0.06)
        with pytest.raises(DeviceError, match="no reply within 0.04 s"):
            arm.read_state()
        assert arm.link_stats[0].stale_replies >= 2
        emulator.faults = Faults()
        time.sleep(0.3)  # the emulator works off its backlog
        arm.read_state()
        assert arm.link_stats[1].bytes_discarded == 0  # late replies were whole frames, not garbage


def test_a_silent_arm_times_out_with_a_device_error(emulator):
    with connect(emulator, timeout_s=0.05, retries=1) as arm:
        emulator.mute_replies = True
        start = time.monotonic()
        with pytest.raises(DeviceError, match=f"{emulator.port}: READ_STATE failed .* no reply within 0.05 s"):
            arm.read_state()
        assert time.monotonic() - start < 0.5


def test_nonexistent_port_is_a_device_error():
    with pytest.raises(DeviceError, match="/dev/no-such-arm: cannot open the port"):
        SerialArm.from_options(port="/dev/no-such-arm").connect()


def test_unplugging_mid_run_is_a_device_error_and_close_still_works(emulator):
    arm = connect(emulator)
    arm.send_velocity(np.full(6, 0.1))
    emulator.disconnect()
    with pytest.raises(DeviceError, match=f"{emulator.port}: .*unplugged"):
        arm.send_velocity(np.full(6, 0.1))
    with pytest.raises(DeviceError, match=r"not usable \((read|write) error \("):  # names the first failure
        arm.read_state()
    arm.close()
    arm.close()


def test_planned_disconnect_fault_unplugs_the_port(emulator_factory):
    emulator = emulator_factory(faults=Faults(disconnect_after_s=0.3))
    with connect(emulator) as arm:
        deadline = time.monotonic() + 2.0
        with pytest.raises(DeviceError, match=f"{emulator.port}: .*unplugged"):
            while time.monotonic() < deadline:
                arm.send_velocity(np.full(6, 0.1))
                time.sleep(0.01)
    assert not os.path.exists(emulator.port)


def test_stop_is_sent_on_close_and_when_the_with_block_raises(emulator):
    arm = connect(emulator)
    arm.send_velocity(np.full(6, 0.3))
    arm.close()
    assert stops(emulator) == 1
    with pytest.raises(RuntimeError):
        with connect(emulator) as arm:
            arm.send_velocity(np.full(6, 0.3))
            raise RuntimeError("controller crashed")
    assert stops(emulator) == 2
    np.testing.assert_array_equal(emulator.commanded_velocity(), np.zeros(6))


def test_the_arm_nacks_corrupted_and_unknown_requests(emulator):
    with serial.Serial(emulator.port, 115200, timeout=1.0) as port:
        bad = bytearray(proto.encode_frame(proto.READ_STATE, 42))
        bad[-1] ^= 0x01
        port.write(bytes(bad) + proto.encode_frame(0x33, 43))
        replies = proto.FrameParser().feed(port.read(18))
    assert [(r.type, r.seq, msg.decode_nack(r.payload)[1]) for r in replies] == [
        (proto.NACK, 42, msg.BAD_CRC), (proto.NACK, 43, msg.UNKNOWN_TYPE)]
    assert emulator.counters().crc_failures == 1


def test_missing_pyserial_names_the_install_command(monkeypatch, emulator):
    monkeypatch.setitem(sys.modules, "serial", None)  # makes `import serial` fail
    with pytest.raises(DependencyNotInstalled, match="pip install pyserial"):
        SerialArm.from_options(port=emulator.port).connect()


def test_the_plugin_and_the_emulator_import_without_pyserial():
    code = ("import sys; sys.modules['serial'] = None; import uvs_plugins.serial_arm, "
            "uvs_plugins.serial_arm.emulator, uvs_plugins.serial_arm.cli")
    subprocess.run([sys.executable, "-c", code], check=True)


def test_config_rejects_bad_options():
    with pytest.raises(ValidationError, match="Extra inputs"):
        SerialArm.from_options(port="/dev/x", baud=9600)
    with pytest.raises(ValidationError, match="finite and > 0"):
        SerialArm.from_options(port="/dev/x", joint_velocity_limit_rad_s=[1.0, -1.0])
    with pytest.raises(ValidationError, match="has 2 entries for n_joints=6"):
        SerialArm.from_options(port="/dev/x", n_joints=6, joint_velocity_limit_rad_s=[1.0, 1.0])


def test_serial_arm_passes_the_arm_driver_conformance_checks(emulator):
    check_stage_class(SerialArm)
    with connect(emulator, joint_velocity_limit_rad_s=0.3) as arm:  # 0.3 is not a float32
        check_arm_driver(arm)
        assert np.all(arm.send_velocity(np.full(6, 5.0)) <= 0.3)


def test_plugin_registers_the_stage_and_the_emulator_command():
    host = PluginHost(discover="builtin")
    assert host.registry.get("arm", "serial_arm") is SerialArm
    assert "arm-emulator" in [name for name, *_ in host.commands()]


def sigint_as_in_a_terminal():
    """A shell without job control starts background commands with SIGINT ignored, and Python keeps
    an ignored SIGINT ignored: the emulator must get Ctrl-C as it would in a terminal, wherever the
    test suite itself was started from."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def test_emulator_command_runs_in_the_foreground_until_ctrl_c():
    process = subprocess.Popen([sys.executable, "-m", "uvs_plugins.serial_arm", "--joints", "2", "--baud", "0"],
                               stdout=subprocess.PIPE, text=True, preexec_fn=sigint_as_in_a_terminal)
    try:
        line = process.stdout.readline()
        assert line.startswith("arm emulator listening on /dev/pts/")
        with SerialArm.from_options(port=line.split()[-1], n_joints=2) as arm:
            np.testing.assert_allclose(arm.send_velocity([0.1, 0.2]), [0.1, 0.2], rtol=1e-6)
        process.send_signal(signal.SIGINT)
        out, _ = process.communicate(timeout=5)
    finally:
        if process.poll() is None:
            os.kill(process.pid, signal.SIGKILL)
    assert process.returncode == 0
    assert "arm emulator stopped: 3 frames ok, 0 CRC failures" in out


def test_emulator_command_powers_the_arm_on_at_the_initial_joints():
    process = subprocess.Popen([sys.executable, "-m", "uvs_plugins.serial_arm", "--joints", "2", "--baud", "0",
                                "--initial-joints", "-0.5", "1.25"], stdout=subprocess.PIPE, text=True,
                               preexec_fn=sigint_as_in_a_terminal)
    try:
        port = process.stdout.readline().split()[-1]
        with SerialArm.from_options(port=port, n_joints=2) as arm:
            np.testing.assert_allclose(arm.read_state().q, [-0.5, 1.25], rtol=1e-7)
        process.send_signal(signal.SIGINT)
        process.communicate(timeout=5)
    finally:
        if process.poll() is None:
            os.kill(process.pid, signal.SIGKILL)
    assert process.returncode == 0


def test_emulator_command_refuses_initial_joints_of_the_wrong_count():
    done = subprocess.run([sys.executable, "-m", "uvs_plugins.serial_arm", "--joints", "2", "--initial-joints", "0.1"],
                          capture_output=True, text=True, timeout=30)
    assert done.returncode == 2
    assert "initial joints: expected 2 values (one per joint), got 1" in done.stderr


def _hello(q_min=(-3.0, -2.0), q_max=(3.0, 2.0), v_max=(1.0, 1.5)):
    return msg.HelloInfo(proto.PROTOCOL_VERSION, 2, 0.25, np.array(q_min, np.float32), np.array(q_max, np.float32),
                         np.array(v_max, np.float32))


class _Link:
    def describe(self) -> str:
        return "serial arm on /dev/ttyFAKE"


@pytest.mark.parametrize("field, hello, says", [
    ("q_min", _hello(q_min=(np.nan, -2.0)), "q_min[0] = nan"),
    ("range", _hello(q_min=(-3.0, 2.5)), "q_min[1] = 2.5, q_max[1] = 2.0: not a range"),
    ("huge", _hello(q_max=(3.0, 1e9)), "beyond +-1000 rad"),
    ("v_max", _hello(v_max=(1.0, np.inf)), "v_max[1] = inf"),
    ("v_max zero", _hello(v_max=(0.0, 1.0)), "v_max[0] = 0.0"),
])
def test_a_hello_reply_with_absurd_limits_is_a_device_error_naming_the_field(field, hello, says):
    arm = SerialArm(SerialArm.Config(port="/dev/ttyFAKE"))
    reply = proto.Frame(proto.HELLO_REPLY, 0, msg.encode_hello_reply(hello))
    with pytest.raises(DeviceError, match="HELLO_REPLY") as caught:
        arm._check_hello(_Link(), reply)
    assert says in str(caught.value)
    assert arm._check_hello(_Link(), proto.Frame(proto.HELLO_REPLY, 0, msg.encode_hello_reply(_hello()))).n_joints == 2


@pytest.mark.parametrize("q, q_dot, says", [
    ((np.nan, 0.0), (0.0, 0.0), "q[0] = nan"),
    ((0.0, 9.0), (0.0, 0.0), "q[1] = 9.0 rad: outside the joint's range [-2, 2]"),
    ((0.0, 0.0), (0.0, np.inf), "q_dot[1] = inf"),
    ((0.0, 0.0), (50.0, 0.0), "q_dot[0] = 50.0 rad/s"),
])
def test_a_crc_valid_state_reply_with_impossible_joints_is_a_device_error_naming_the_field(q, q_dot, says):
    arm = SerialArm(SerialArm.Config(port="/dev/ttyFAKE"))
    arm.device_info, arm._link = _hello(), _Link()
    report = msg.StateReport(0, 0, np.array(q, np.float32), np.array(q_dot, np.float32))
    with pytest.raises(DeviceError, match="STATE reply") as caught:
        arm._joint_state(proto.Frame(proto.STATE, 0, msg.encode_state(report)), 0.0)
    assert says in str(caught.value)
    fine = msg.StateReport(0, 0, np.array([0.1, 2.2], np.float32), np.array([0.5, -1.0], np.float32))
    assert arm._joint_state(proto.Frame(proto.STATE, 0, msg.encode_state(fine)), 0.0).q[1] == pytest.approx(2.2)
