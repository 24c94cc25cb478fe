"""SerialLink, the request/reply layer of serial_arm, against a scripted port: each request frame
written is answered with the bytes a script returns for it (a reply, a NACK, garbage, a stale
frame, nothing), so every branch of the retry logic and every counter is checked exactly, in
milliseconds and without a pty (the emulator tests in test_serial_arm.py check the whole driver)."""

from __future__ import annotations

import sys
import time
import types

import pytest

from uvs_core.errors import DeviceError
from uvs_plugins.serial_arm import link as link_module
from uvs_plugins.serial_arm import messages as msg
from uvs_plugins.serial_arm import protocol as proto
from uvs_plugins.serial_arm.link import CommandRejected, SerialLink

TIMEOUT_S = 0.03
READ_WAIT_S = 0.005  # what a real port's read(1) waits when nothing arrives


class ScriptedPort:
    """The bytes `answer(request, attempt)` returns are what arrives after each write."""

    def __init__(self, answer):
        self.answer = answer
        self.requests: list[proto.Frame] = []
        self.inbox = bytearray()
        self.polls = 0
        self.reads: list[int] = []
        self.closed = False
        self.fail_on: str | None = None  # "write" or "read": that call raises OSError

    def write(self, data: bytes) -> None:
        if self.fail_on == "write":
            raise OSError("write failed: device gone")
        (request,) = proto.FrameParser().feed(data)
        self.requests.append(request)
        self.inbox += self.answer(request, len(self.requests))

    @property
    def in_waiting(self) -> int:
        self.polls += 1
        if self.fail_on == "read":
            raise OSError("read failed: device gone")
        return len(self.inbox)

    def read(self, size: int) -> bytes:
        self.reads.append(size)
        if not self.inbox:
            time.sleep(READ_WAIT_S)
        data = bytes(self.inbox[:size])
        del self.inbox[:size]
        return data

    def close(self) -> None:
        self.closed = True


def ack(request: proto.Frame, seq: int | None = None) -> bytes:
    return proto.encode_frame(proto.ACK, request.seq if seq is None else seq, msg.encode_ack(request.type))


def nack(request: proto.Frame, code: int) -> bytes:
    return proto.encode_frame(proto.NACK, request.seq, msg.encode_nack(request.type, code))


def corrupted(frame: bytes) -> bytes:
    return frame[:-1] + bytes([frame[-1] ^ 0xFF])


def linked(answer, retries: int = 2) -> tuple[SerialLink, ScriptedPort]:
    serial_link = SerialLink("/dev/ttyFAKE", 115200, TIMEOUT_S, retries)
    port = ScriptedPort(answer)
    serial_link._port = port
    return serial_link, port


def stop(serial_link: SerialLink, retries: int | None = None) -> proto.Frame:
    reply, _ = serial_link.request(proto.STOP, b"", proto.ACK, reply_length=1, retries=retries)
    return reply


def test_each_request_gets_the_next_sequence_number_and_its_own_reply():
    serial_link, port = linked(lambda request, attempt: ack(request))
    before = time.monotonic()
    reply, received_at = serial_link.request(proto.STOP, b"", proto.ACK, reply_length=1)
    assert before <= received_at <= time.monotonic()
    assert (reply.type, reply.seq, msg.decode_ack(reply.payload)) == (proto.ACK, 1, proto.STOP)
    stop(serial_link)
    serial_link._seq = 0xFF
    stop(serial_link)
    assert [request.seq for request in port.requests] == [1, 2, 0]  # wraps at a byte
    assert (serial_link.stats.requests, serial_link.stats.retries, serial_link.stats.timeouts) == (3, 0, 0)
    assert serial_link.stats.stale_replies == serial_link.stats.corrupted_replies == 0


def test_a_nack_saying_our_request_arrived_corrupted_is_retried_with_a_new_number():
    serial_link, port = linked(lambda request, attempt: nack(request, msg.BAD_CRC) if attempt == 1 else ack(request))
    assert stop(serial_link).seq == 2
    assert [request.seq for request in port.requests] == [1, 2]
    assert (serial_link.stats.nacked_requests, serial_link.stats.retries, serial_link.stats.requests) == (1, 1, 1)


def test_a_request_nacked_every_time_fails_naming_the_problem_and_the_attempts():
    serial_link, port = linked(lambda request, attempt: nack(request, msg.BAD_CRC))
    with pytest.raises(DeviceError) as caught:
        stop(serial_link)
    assert str(caught.value).startswith("serial arm on /dev/ttyFAKE: STOP failed after 3 attempt(s), last problem: "
                                        "the arm received our request corrupted (so far 0 CRC failures")
    assert (serial_link.stats.nacked_requests, serial_link.stats.retries) == (3, 2)


def test_any_other_nack_is_a_command_rejected_with_its_code_at_once():
    serial_link, port = linked(lambda request, attempt: nack(request, msg.OUT_OF_RANGE))
    with pytest.raises(CommandRejected) as caught:
        stop(serial_link)
    assert caught.value.code == msg.OUT_OF_RANGE
    assert str(caught.value) == f"serial arm on /dev/ttyFAKE rejected STOP: {msg.describe_error(msg.OUT_OF_RANGE)}"
    assert len(port.requests) == 1 and serial_link.stats.retries == 0


def test_a_reply_of_the_wrong_type_is_asked_again_and_named_when_it_persists():
    def answer(request, attempt):
        return proto.encode_frame(proto.STATE, request.seq, b"") if attempt < 3 else ack(request)

    serial_link, port = linked(answer)
    assert stop(serial_link).type == proto.ACK and serial_link.stats.retries == 2
    serial_link, port = linked(lambda request, attempt: proto.encode_frame(proto.STATE, request.seq, b""))
    with pytest.raises(DeviceError, match=r"after 3 attempt\(s\), last problem: answered STATE instead of ACK "):
        stop(serial_link)


def test_a_reply_of_the_wrong_length_counts_as_corrupted_and_is_asked_again():
    def answer(request, attempt):
        return proto.encode_frame(proto.ACK, request.seq, b"\x04\x00\x00") if attempt == 1 else ack(request)

    serial_link, port = linked(answer)
    assert stop(serial_link).seq == 2
    assert (serial_link.stats.corrupted_replies, serial_link.stats.retries) == (1, 1)
    serial_link, port = linked(lambda request, attempt: proto.encode_frame(proto.ACK, request.seq, b"\x04\x00\x00"))
    with pytest.raises(DeviceError, match=r"last problem: ACK of 3 bytes, expected 1 "):
        stop(serial_link)
    assert serial_link.stats.corrupted_replies == 3


def test_a_reply_that_fails_its_crc_is_asked_again_at_once_not_after_the_timeout():
    serial_link, port = linked(lambda request, attempt: corrupted(ack(request)) if attempt == 1 else ack(request))
    assert stop(serial_link).seq == 2
    assert (serial_link.stats.corrupted_replies, serial_link.stats.timeouts, serial_link.stats.retries) == (1, 0, 1)
    serial_link, port = linked(lambda request, attempt: corrupted(ack(request)))
    with pytest.raises(DeviceError, match=r"last problem: corrupted reply \(CRC or length check failed\) "
                                          r"\(so far 3 CRC failures, 0 bad lengths"):
        stop(serial_link)
    assert serial_link.stats.corrupted_replies == 3 and serial_link.stats.timeouts == 0


def test_a_late_reply_to_an_earlier_attempt_and_a_request_echo_are_dropped_as_stale():
    def answer(request, attempt):
        echo = proto.encode_frame(proto.HELLO, request.seq, b"")  # a request type, not a reply
        return ack(request, seq=request.seq - 1) + echo + ack(request)

    serial_link, port = linked(answer)
    assert stop(serial_link).seq == 1
    assert serial_link.stats.stale_replies == 2 and serial_link.stats.retries == 0


def test_a_silent_arm_times_out_each_attempt_waiting_on_the_port_not_spinning():
    serial_link, port = linked(lambda request, attempt: b"", retries=1)
    with pytest.raises(DeviceError) as caught:
        stop(serial_link)
    assert f"STOP failed after 2 attempt(s), last problem: no reply within {TIMEOUT_S} s" in str(caught.value)
    assert (serial_link.stats.timeouts, serial_link.stats.retries) == (2, 1)
    # Each wait is a read of one byte (the port's own timeout); a loop that polled without
    # waiting would ask the port thousands of times in the 60 ms.
    assert set(port.reads) == {1} and port.polls <= 2 * (TIMEOUT_S / READ_WAIT_S + 3)
    # past each deadline one last look, without waiting: one poll more than reads per attempt
    assert port.polls == len(port.reads) + 2


def test_retries_given_to_one_request_override_the_links():
    serial_link, port = linked(lambda request, attempt: b"")
    with pytest.raises(DeviceError, match=r"after 1 attempt\(s\)"):
        stop(serial_link, retries=0)
    assert len(port.requests) == 1


def test_bytes_that_arrived_by_the_deadline_are_read_without_waiting_for_more():
    class LateReply(ScriptedPort):
        def read(self, size):  # the reply lands while the link sleeps in its last wait
            if not self.inbox and size == 1:
                self.reads.append(size)
                time.sleep(TIMEOUT_S)
                self.inbox += ack(self.requests[-1])
                return b""
            return super().read(size)

    serial_link = SerialLink("/dev/ttyFAKE", 115200, TIMEOUT_S, retries=0)
    serial_link._port = port = LateReply(lambda request, attempt: b"")
    assert stop(serial_link).seq == 1
    assert serial_link.stats.timeouts == 0 and port.reads == [1, len(ack(port.requests[-1]))]


def test_a_false_start_of_frame_is_abandoned_once_the_line_is_quiet_and_the_reply_behind_it_taken():
    # a stray A5 5A with a length byte claiming 150 bytes holds the real reply behind it as a partial
    # frame; only the deadline, with the line quiet, can tell that the rest is not coming
    false_start = proto.SOF + bytes([150, proto.ACK, 0])
    serial_link, port = linked(lambda request, attempt: false_start + ack(request), retries=0)
    assert stop(serial_link).seq == 1
    assert serial_link.parser.counters.truncated == 1 and serial_link.stats.timeouts == 0


def test_a_partial_frame_still_arriving_at_the_deadline_is_not_abandoned():
    class Trickle(ScriptedPort):  # a byte now and then: the line is never quiet
        def read(self, size):
            time.sleep(0.001)
            return proto.SOF[:1] if size == 1 else super().read(size)

    serial_link = SerialLink("/dev/ttyFAKE", 115200, TIMEOUT_S, retries=0)
    serial_link._port = Trickle(lambda request, attempt: proto.SOF + bytes([150, proto.ACK, 0]) + ack(request))
    with pytest.raises(DeviceError, match="no reply within"):
        stop(serial_link)
    assert serial_link.parser.counters.truncated == 0 and serial_link.stats.timeouts == 1


@pytest.mark.parametrize("action", ["write", "read"])
def test_a_port_error_breaks_the_link_closes_the_port_and_names_itself(action):
    serial_link, port = linked(lambda request, attempt: ack(request))
    port.fail_on = action
    with pytest.raises(DeviceError) as caught:
        stop(serial_link)
    assert str(caught.value) == (f"serial arm on /dev/ttyFAKE: {action} error ({action} failed: device gone); the port "
                                 "disappeared or the arm was unplugged or powered off")
    assert isinstance(caught.value.__cause__, OSError)
    assert port.closed and serial_link._port is None
    assert serial_link.broken == f"{action} error ({action} failed: device gone)"
    with pytest.raises(DeviceError) as again:
        stop(serial_link)
    assert str(again.value) == (f"serial arm on /dev/ttyFAKE: the port is not usable ({action} error ({action} failed: "
                                "device gone))")


def test_a_request_on_a_link_never_opened_names_that():
    serial_link = SerialLink("/dev/ttyFAKE", 115200, TIMEOUT_S, retries=0)
    with pytest.raises(DeviceError) as caught:
        stop(serial_link)
    assert str(caught.value) == "serial arm on /dev/ttyFAKE: the port is not usable (not open)"
    with pytest.raises(DeviceError) as read_unopened:
        serial_link._read(wait=False)
    assert str(read_unopened.value) == "serial arm on /dev/ttyFAKE: the port is not open"


class RecordingSerial:
    opened: list[tuple[tuple, dict]] = []

    def __init__(self, *args, **kwargs):
        if args[0] == "/dev/missing":
            raise OSError(2, "No such file or directory")
        RecordingSerial.opened.append((args, kwargs))
        self.flushed = False

    def reset_input_buffer(self):
        self.flushed = True

    def close(self):
        raise OSError("already gone")


def test_open_asks_for_an_exclusive_port_with_short_reads_and_a_write_timeout(monkeypatch):
    monkeypatch.setitem(sys.modules, "serial", types.SimpleNamespace(Serial=RecordingSerial))
    RecordingSerial.opened.clear()
    serial_link = SerialLink("/dev/ttyFAKE", 57600, 0.2, retries=0)
    serial_link.open()
    assert RecordingSerial.opened == [(("/dev/ttyFAKE", 57600), {"timeout": 0.01, "write_timeout": 0.2,
                                                                "exclusive": True})]
    assert serial_link._port.flushed  # what a booting board printed is not taken for a reply
    serial_link.close()  # a port already gone closes quietly
    assert serial_link._port is None
    with pytest.raises(DeviceError) as caught:
        SerialLink("/dev/missing", 57600, 0.2, retries=0).open()
    assert str(caught.value) == ("serial arm on /dev/missing: cannot open the port ([Errno 2] No such file or "
                                 "directory); check that the arm is plugged in and the port name is right")


def test_without_pyserial_the_link_names_the_install_command(monkeypatch):
    monkeypatch.setitem(sys.modules, "serial", None)  # import serial raises ImportError
    with pytest.raises(link_module.DependencyNotInstalled) as caught:
        SerialLink("/dev/ttyFAKE", 57600, 0.2, retries=0).open()
    assert str(caught.value) == "the serial_arm plugin needs pyserial: pip install pyserial"
