"""The serial arm protocol's framing and payloads, and the worked examples in docs/serial-protocol.md."""

import random
import re

import numpy as np
import pytest
from checkout import ROOT

from uvs_plugins.serial_arm import messages as msg
from uvs_plugins.serial_arm import protocol as proto

DOC = ROOT / "docs" / "serial-protocol.md"


def hex_bytes(text: str) -> bytes:
    return bytes.fromhex(text.replace(" ", ""))


def documented_frames() -> list[bytes]:
    """Every frame written out in a ```text block of the protocol page, in order."""
    blocks = re.findall(r"```text\n(.*?)```", DOC.read_text(), flags=re.S)
    return [hex_bytes(line) for block in blocks for line in block.splitlines() if line.strip()]


# The documented examples, built with the encoders, in the order the page lists them.
TWO_JOINT_INFO = msg.HelloInfo(1, 2, 0.25, np.array([-3.0, -3.0]), np.array([3.0, 3.0]), np.array([1.0, 1.0]))
EXAMPLE_STATE = msg.StateReport(1_000_000, 0, np.array([0.5, -1.0]), np.array([0.25, 0.0]))
EXAMPLES = [
    proto.encode_frame(proto.HELLO, 1, msg.encode_hello(1)),
    proto.encode_frame(proto.HELLO_REPLY, 1, msg.encode_hello_reply(TWO_JOINT_INFO)),
    proto.encode_frame(proto.SET_VELOCITY, 2, msg.encode_velocity(np.array([0.5, -0.25]))),
    proto.encode_frame(proto.STATE, 2, msg.encode_state(EXAMPLE_STATE)),
    proto.encode_frame(proto.READ_STATE, 3),
    proto.encode_frame(proto.STOP, 4),
    proto.encode_frame(proto.ACK, 4, msg.encode_ack(proto.STOP)),
    proto.encode_frame(proto.HEARTBEAT, 5),
    proto.encode_frame(proto.NACK, 6, msg.encode_nack(proto.SET_VELOCITY, msg.WATCHDOG_TRIPPED)),
]


def bitwise_crc16_ccitt_false(data: bytes) -> int:
    """The CRC from its definition, one bit at a time: an independent reference."""
    crc = 0xFFFF
    for byte in data:
        crc ^= byte << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1021) if crc & 0x8000 else (crc << 1)
            crc &= 0xFFFF
    return crc


def test_crc_is_ccitt_false():
    assert proto.crc16_ccitt_false(b"123456789") == 0x29B1
    assert proto.crc16_ccitt_false(b"") == 0xFFFF
    rng = random.Random(1)
    for _ in range(50):
        data = bytes(rng.randrange(256) for _ in range(rng.randrange(1, 80)))
        assert proto.crc16_ccitt_false(data) == bitwise_crc16_ccitt_false(data)


def test_documented_examples_match_the_encoders_byte_for_byte():
    assert documented_frames() == EXAMPLES
    # encoded inside the test too (EXAMPLES is built at import): a request with no payload
    # is the bare header and CRC
    assert [proto.encode_frame(proto.READ_STATE, 3), proto.encode_frame(proto.STOP, 4)] == documented_frames()[4:6]


def test_documented_crc_values_are_those_of_the_frames():
    text = DOC.read_text()
    for frame in EXAMPLES:
        assert f"CRC `0x{int.from_bytes(frame[-2:], 'little'):04X}`" in text


def test_documented_examples_decode_to_what_the_page_says():
    frames = proto.FrameParser().feed(b"".join(documented_frames()))
    assert [(f.type, f.seq) for f in frames] == [
        (proto.HELLO, 1), (proto.HELLO_REPLY, 1), (proto.SET_VELOCITY, 2), (proto.STATE, 2),
        (proto.READ_STATE, 3), (proto.STOP, 4), (proto.ACK, 4), (proto.HEARTBEAT, 5), (proto.NACK, 6)]
    hello, info, velocity, state, _, _, ack, _, nack = frames
    assert hello.payload == bytes([proto.PROTOCOL_VERSION])
    decoded = msg.decode_hello_reply(info.payload)
    assert (decoded.version, decoded.n_joints, decoded.watchdog_s) == (1, 2, 0.25)
    np.testing.assert_array_equal(decoded.q_min, [-3, -3])
    np.testing.assert_array_equal(decoded.v_max, [1, 1])
    np.testing.assert_array_equal(msg.decode_velocity(velocity.payload, 2), [0.5, -0.25])
    report = msg.decode_state(state.payload, 2)
    assert (report.device_time_us, report.flags) == (1_000_000, 0)
    np.testing.assert_array_equal(report.q, [0.5, -1.0])
    np.testing.assert_array_equal(report.q_dot, [0.25, 0.0])
    assert msg.decode_ack(ack.payload) == proto.STOP
    assert msg.decode_nack(nack.payload) == (proto.SET_VELOCITY, msg.WATCHDOG_TRIPPED)


def test_parser_reassembles_frames_fed_one_byte_at_a_time():
    parser = proto.FrameParser()
    out = [item for byte in b"".join(EXAMPLES) for item in parser.feed(bytes([byte]))]
    assert [proto.encode_frame(f.type, f.seq, f.payload) for f in out] == EXAMPLES
    assert parser.pending == 0
    assert parser.counters.frames_ok == len(EXAMPLES)


def test_parser_skips_and_counts_garbage_between_frames():
    parser = proto.FrameParser()
    garbage = b"\x00\xff hello \x5a\xa5"  # includes the start bytes in the wrong order
    out = parser.feed(garbage + EXAMPLES[4] + garbage + EXAMPLES[5] + b"\xa5")
    assert [f.type for f in out] == [proto.READ_STATE, proto.STOP]
    assert parser.counters.bytes_discarded == 2 * len(garbage)
    assert parser.pending == 1  # a trailing A5 may start the next frame
    assert parser.feed(EXAMPLES[7][1:])[0].type == proto.HEARTBEAT


def test_every_single_bit_error_is_detected_and_the_next_frame_still_parses():
    frame, following = EXAMPLES[3], EXAMPLES[6]
    for bit in range(len(proto.SOF) * 8, len(frame) * 8):
        damaged = bytearray(frame)
        damaged[bit // 8] ^= 1 << (bit % 8)
        parser = proto.FrameParser()
        # A corrupted LEN may make the parser wait for more bytes: the frame after it must
        # still come out, possibly once more bytes follow.
        out = parser.feed(bytes(damaged) + following) + parser.feed(following * 40)
        frames = [item for item in out if isinstance(item, proto.Frame)]
        errors = [item for item in out if isinstance(item, proto.FrameError)]
        assert frames and frames[0] == proto.Frame(proto.ACK, 4, b"\x04"), f"bit {bit}"
        assert errors, f"bit {bit} went undetected"
        assert parser.counters.crc_errors + parser.counters.length_errors == len(errors)


def test_oversized_length_is_rejected_without_waiting():
    parser = proto.FrameParser()
    out = parser.feed(b"\xa5\x5a\xff\x02\x00" + EXAMPLES[4])
    assert out[0] == proto.FrameError("length", 0x02, 0x00)
    assert out[1] == proto.Frame(proto.READ_STATE, 3, b"")
    assert parser.counters.length_errors == 1


def test_false_start_inside_garbage_cannot_swallow_the_following_frame():
    parser = proto.FrameParser()
    # Garbage that looks like the head of a frame with 16 payload bytes, then real 7-byte frames.
    out = parser.feed(b"\xa5\x5a\x10\x82\x09" + EXAMPLES[4])
    assert out == []  # still waiting for the claimed 23 bytes
    out = parser.feed(EXAMPLES[5] + EXAMPLES[7])
    assert isinstance(out[0], proto.FrameError) and out[0].kind == "crc"
    assert [f.type for f in out[1:]] == [proto.READ_STATE, proto.STOP, proto.HEARTBEAT]


def test_a_partial_frame_can_be_abandoned_when_the_line_goes_quiet():
    parser = proto.FrameParser()
    assert parser.feed(b"\xa5\x5a\xc4\x82\x07" + EXAMPLES[4]) == []  # waits for 196 bytes
    assert parser.abandon_partial() == [proto.FrameError("truncated", 0x82, 0x07),
                                        proto.Frame(proto.READ_STATE, 3, b"")]
    assert parser.counters.truncated == 1 and parser.pending == 0
    parser.feed(b"\xa5\x5a")
    assert parser.abandon_partial() == [] and parser.pending == 0  # too short to be a frame head


def test_abandoning_partial_frames_counts_every_byte_it_drops():
    parser = proto.FrameParser()
    parser.feed(b"\xa5\x5a\xc4\x82\x07" + EXAMPLES[4])
    parser.abandon_partial()
    # The head's first byte goes, and the 4 behind it are skipped to the next start of frame.
    assert (parser.counters.truncated, parser.counters.bytes_discarded) == (1, 4)
    parser.feed(b"\xa5\x5a\x10\x82\x09")  # exactly a frame head: a truncated frame, not noise
    assert parser.abandon_partial() == [proto.FrameError("truncated", 0x82, 0x09)]
    assert (parser.counters.truncated, parser.counters.bytes_discarded) == (2, 8)
    parser.feed(b"\xa5\x5a\x10\x82")  # shorter than a head: dropped as noise
    assert parser.abandon_partial() == []
    assert (parser.counters.truncated, parser.counters.bytes_discarded, parser.pending) == (2, 12, 0)


def test_payload_decoders_refuse_wrong_lengths():
    with pytest.raises(msg.MessageError, match="STATE payload has 3 bytes, expected 21"):
        msg.decode_state(b"abc", 2)
    with pytest.raises(msg.MessageError, match="^SET_VELOCITY payload has 12 bytes, expected 8$"):
        msg.decode_velocity(bytes(12), 2)
    with pytest.raises(msg.MessageError, match="^ACK payload has 2 bytes, expected 1$"):
        msg.decode_ack(bytes(2))
    with pytest.raises(msg.MessageError, match="^NACK payload has 1 bytes, expected 2$"):
        msg.decode_nack(bytes(1))
    with pytest.raises(msg.MessageError, match="17 joints"):
        msg.decode_hello_reply(bytes([1, 17, 0, 0]))
    with pytest.raises(ValueError, match="exceeds"):
        proto.encode_frame(proto.STATE, 0, bytes(proto.MAX_PAYLOAD + 1))


def test_float32_round_trip_and_state_flags():
    q = np.array([0.1, -2.5, 3.0])
    report = msg.decode_state(msg.encode_state(msg.StateReport(2**32 + 5, msg.FLAG_WATCHDOG_TRIPPED, q, -q)), 3)
    assert report.device_time_us == 5  # the device clock wraps at 2**32
    assert report.watchdog_tripped
    np.testing.assert_allclose(report.q, q, rtol=1e-7)


def test_error_codes_are_described_and_unknown_ones_named_by_number():
    assert msg.describe_error(msg.WATCHDOG_TRIPPED) == msg.ERROR_DESCRIPTIONS[msg.WATCHDOG_TRIPPED]
    assert msg.describe_error(200) == "error code 200"


@pytest.mark.parametrize("n", [1, proto.MAX_JOINTS])
def test_hello_reply_fields_round_trip_over_their_whole_unsigned_range(n):
    # version and joint count are unsigned bytes, the watchdog an unsigned 16-bit count of ms
    info = msg.HelloInfo(200, n, 40.0, -np.arange(n) - 1.0, np.arange(n) + 1.0, np.full(n, 2.5))
    payload = msg.encode_hello_reply(info)
    assert payload[:4] == bytes([200, n]) + (40000).to_bytes(2, "little")
    back = msg.decode_hello_reply(payload)
    assert (back.version, back.n_joints, back.watchdog_s) == (200, n, 40.0)
    assert back.q_min.tolist() == info.q_min.tolist() and back.v_max.tolist() == [2.5] * n
    with pytest.raises(msg.MessageError, match=rf"^HELLO_REPLY payload has {len(payload) - 1} bytes, expected "
                                               rf"{len(payload)}$"):
        msg.decode_hello_reply(payload[:-1])
    with pytest.raises(msg.MessageError, match="^HELLO_REPLY reports 0 joints, the protocol allows 1 to 16$"):
        msg.decode_hello_reply(bytes([1, 0, 0, 0]))


def test_state_header_fields_are_unsigned():
    report = msg.StateReport(3_000_000_000, 0xFF, np.zeros(1), np.zeros(1))
    payload = msg.encode_state(report)
    assert payload[:5] == (3_000_000_000).to_bytes(4, "little") + b"\xff"
    back = msg.decode_state(payload, 1)
    assert (back.device_time_us, back.flags) == (3_000_000_000, 0xFF)


def test_unknown_frame_types_are_named_by_number():
    assert proto.type_name(proto.STATE) == "STATE" and proto.type_name(0x07) == "type 0x07"


def test_the_largest_payload_is_encoded_and_one_byte_more_refused():
    frame = proto.encode_frame(proto.HELLO_REPLY, 1, bytes(proto.MAX_PAYLOAD))
    assert proto.FrameParser().feed(frame) == [proto.Frame(proto.HELLO_REPLY, 1, bytes(proto.MAX_PAYLOAD))]


def test_rejected_candidates_count_each_error_and_every_byte_skipped():
    parser = proto.FrameParser()
    # a header alone claiming too long a payload is refused at once, without waiting for more bytes
    assert parser.feed(b"\xa5\x5a\xff\x02\x07") == [proto.FrameError("length", 0x02, 0x07)]
    assert parser.feed(b"\xa5\x5a\xfe\x02\x08") == [proto.FrameError("length", 0x02, 0x08)]
    assert parser.counters.length_errors == 2
    # the search resumes one byte after each rejected start: the other 4 bytes of each header,
    # holding no start of frame, are discarded and counted
    assert parser.counters.bytes_discarded == 2 * 4
    damaged = bytearray(EXAMPLES[4])
    damaged[-1] ^= 0xFF
    parser = proto.FrameParser()
    out = parser.feed(bytes(damaged) + EXAMPLES[4])
    assert out == [proto.FrameError("crc", proto.READ_STATE, 3), proto.Frame(proto.READ_STATE, 3, b"")]
    assert parser.counters.bytes_discarded == len(damaged) - 1 and parser.counters.crc_errors == 1
