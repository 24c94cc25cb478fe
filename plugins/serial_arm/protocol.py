"""Framing of the serial arm protocol, version 1 (docs/serial-protocol.md): pure functions, no I/O.

A frame is  A5 5A | LEN | TYPE | SEQ | PAYLOAD (LEN bytes) | CRC16 (little-endian)
with the CRC-16/CCITT-FALSE computed over LEN, TYPE, SEQ and PAYLOAD.
"""

from __future__ import annotations

import binascii
from dataclasses import dataclass

PROTOCOL_VERSION = 1
SOF = b"\xa5\x5a"
HEADER_SIZE = 5  # SOF (2) + LEN + TYPE + SEQ
CRC_SIZE = 2
MAX_JOINTS = 16
MAX_PAYLOAD = 4 + 12 * MAX_JOINTS  # the largest message: HELLO_REPLY of a 16-joint arm

# Message types. Requests (host -> arm) have the high bit clear, replies (arm -> host) set.
HELLO = 0x01
SET_VELOCITY = 0x02
READ_STATE = 0x03
STOP = 0x04
HEARTBEAT = 0x05
HELLO_REPLY = 0x81
STATE = 0x82
ACK = 0x8E
NACK = 0x8F

TYPE_NAMES = {HELLO: "HELLO", SET_VELOCITY: "SET_VELOCITY", READ_STATE: "READ_STATE", STOP: "STOP",
              HEARTBEAT: "HEARTBEAT", HELLO_REPLY: "HELLO_REPLY", STATE: "STATE", ACK: "ACK", NACK: "NACK"}


def type_name(frame_type: int) -> str:
    return TYPE_NAMES.get(frame_type, f"type 0x{frame_type:02x}")


def crc16_ccitt_false(data: bytes) -> int:
    """CRC-16/CCITT-FALSE: poly 0x1021, init 0xFFFF, no reflection, no final xor, which is what
    binascii.crc_hqx computes from that initial value. crc16_ccitt_false(b"123456789") == 0x29B1."""
    return binascii.crc_hqx(data, 0xFFFF)


@dataclass(frozen=True)
class Frame:
    """A frame whose CRC checked out."""

    type: int
    seq: int
    payload: bytes


@dataclass(frozen=True)
class FrameError:
    """A frame candidate that was rejected: `kind` is "crc", "length" or "truncated" (abandoned
    incomplete when the line went quiet). `type` and `seq` are as
    received, so they may themselves be corrupt (a device uses them only to address a NACK)."""

    kind: str
    type: int
    seq: int


def encode_frame(frame_type: int, seq: int, payload: bytes = b"") -> bytes:
    if len(payload) > MAX_PAYLOAD:
        raise ValueError(f"payload of {len(payload)} bytes exceeds the protocol's {MAX_PAYLOAD}")
    body = bytes((len(payload), frame_type & 0xFF, seq & 0xFF)) + payload
    return SOF + body + crc16_ccitt_false(body).to_bytes(2, "little")


@dataclass
class ParserCounters:
    frames_ok: int = 0
    crc_errors: int = 0
    length_errors: int = 0
    truncated: int = 0  # incomplete frames abandoned because the line went quiet
    bytes_discarded: int = 0  # bytes skipped while hunting for a start of frame


class FrameParser:
    """Streaming parser: feed it whatever bytes arrived, get back the complete frames.

    It keeps partial frames between calls. After a rejected candidate it resumes the search one
    byte after that candidate's start, not after its claimed end, so a corrupted length byte or a
    start-of-frame pattern inside garbage cannot swallow the real frames behind it.
    """

    def __init__(self, max_payload: int = MAX_PAYLOAD):
        self.max_payload = max_payload
        self.counters = ParserCounters()
        self._buffer = bytearray()

    @property
    def pending(self) -> int:
        """Bytes held back as the start of an incomplete frame."""
        return len(self._buffer)

    def feed(self, data: bytes) -> list[Frame | FrameError]:
        self._buffer += data
        out: list[Frame | FrameError] = []
        while True:
            item = self._next()
            if item is None:
                return out
            out.append(item)

    def abandon_partial(self) -> list[Frame | FrameError]:
        """Give up on the incomplete frame at the head of the buffer, because the line went quiet
        and the rest is not coming (e.g. a corrupted LEN claimed too many bytes), and parse the
        bytes behind it."""
        if len(self._buffer) < HEADER_SIZE:
            self.counters.bytes_discarded += len(self._buffer)
            self._buffer.clear()
            return []
        self.counters.truncated += 1
        rejected = FrameError("truncated", self._buffer[3], self._buffer[4])
        del self._buffer[:1]
        return [rejected] + self.feed(b"")

    def _next(self) -> Frame | FrameError | None:
        buffer, counters = self._buffer, self.counters
        start = buffer.find(SOF)
        if start < 0:
            # Keep a trailing A5: it may be the first half of a start-of-frame.
            keep = 1 if buffer.endswith(SOF[:1]) else 0
            counters.bytes_discarded += len(buffer) - keep
            del buffer[:len(buffer) - keep]
            return None
        counters.bytes_discarded += start
        del buffer[:start]
        if len(buffer) < HEADER_SIZE:
            return None
        length, frame_type, seq = buffer[2], buffer[3], buffer[4]
        if length > self.max_payload:
            counters.length_errors += 1
            del buffer[:1]
            return FrameError("length", frame_type, seq)
        end = HEADER_SIZE + length + CRC_SIZE
        if len(buffer) < end:
            return None
        body = bytes(buffer[2:HEADER_SIZE + length])
        if crc16_ccitt_false(body) != int.from_bytes(buffer[end - CRC_SIZE:end], "little"):
            counters.crc_errors += 1
            del buffer[:1]
            return FrameError("crc", frame_type, seq)
        del buffer[:end]
        counters.frames_ok += 1
        return Frame(frame_type, seq, body[3:])
