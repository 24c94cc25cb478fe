"""A serial port speaking the arm protocol: one request, one matching reply, with timeouts and
retries. Every failure becomes a uvs_core.errors.DeviceError naming the port.

All requests of protocol version 1 are idempotent, so a retry is a fresh request with a new
sequence number and a late reply to an earlier attempt is recognised by its old number and dropped.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import NoReturn

from uvs_core.errors import DependencyNotInstalled, DeviceError

from . import messages as msg
from . import protocol as proto

QUIET_LINE_S = 0.005  # silence after which a partial frame is taken to be cut short


class CommandRejected(DeviceError):
    """The arm answered NACK; `code` is one of the error codes in messages."""

    def __init__(self, message: str, code: int):
        super().__init__(message)
        self.code = code


@dataclass
class LinkStats:
    """What one link went through: the frame parser's own counters are in `parser.counters`."""

    requests: int = 0
    retries: int = 0
    timeouts: int = 0
    corrupted_replies: int = 0  # attempts cut short by a rejected frame (CRC or length)
    stale_replies: int = 0  # replies to an earlier attempt, or unsolicited frames
    nacked_requests: int = 0  # the arm reported our request as corrupted


def _import_pyserial():
    try:
        import serial
    except ImportError:
        raise DependencyNotInstalled("the serial_arm plugin needs pyserial: pip install pyserial") from None
    return serial


class SerialLink:
    def __init__(self, port: str, baudrate: int, timeout_s: float, retries: int):
        self.port_name, self.baudrate, self.timeout_s, self.retries = port, baudrate, timeout_s, retries
        self.parser = proto.FrameParser()
        self.stats = LinkStats()
        self.broken: str | None = None  # why the port is unusable, once it failed
        self._port = None
        self._seq = 0

    def describe(self) -> str:
        return f"serial arm on {self.port_name}"

    def open(self) -> None:
        serial = _import_pyserial()
        try:
            # A short read timeout: reads return as soon as a byte is there, and the reply
            # deadline is enforced by the loop in _await_reply.
            self._port = serial.Serial(self.port_name, self.baudrate, timeout=min(self.timeout_s, 0.01),
                                       write_timeout=self.timeout_s, exclusive=True)
            self._port.reset_input_buffer()  # whatever a booting board printed
        except (OSError, ValueError) as exc:
            raise DeviceError(f"{self.describe()}: cannot open the port ({exc}); check that the arm "
                              f"is plugged in and the port name is right") from exc

    def close(self) -> None:
        if self._port is not None:
            try:
                self._port.close()
            except OSError:
                pass  # the port is gone already, which is what close wants
            self._port = None

    def request(self, frame_type: int, payload: bytes, reply_type: int, reply_length: int | None = None,
                retries: int | None = None) -> tuple[proto.Frame, float]:
        """Send a request and return (the reply frame, time.monotonic() when it was complete).

        reply_length: the payload size the reply must have; another is treated as corrupted
        (a damaged LEN can, once in 65536, come with a CRC that happens to match)."""
        if self.broken is not None or self._port is None:
            raise DeviceError(f"{self.describe()}: the port is not usable ({self.broken or 'not open'})")
        attempts = 1 + (self.retries if retries is None else retries)
        name = proto.type_name(frame_type)
        self.stats.requests += 1
        problem = ""
        for attempt in range(attempts):
            self.stats.retries += attempt > 0
            self._seq = (self._seq + 1) & 0xFF
            self._write(proto.encode_frame(frame_type, self._seq, payload))
            reply, received_at, problem = self._await_reply(self._seq, time.monotonic() + self.timeout_s)
            if reply is None:
                continue
            if reply.type == proto.NACK:
                _, code = msg.decode_nack(reply.payload)
                if code == msg.BAD_CRC:
                    self.stats.nacked_requests += 1
                    problem = "the arm received our request corrupted"
                    continue
                raise CommandRejected(f"{self.describe()} rejected {name}: {msg.describe_error(code)}", code)
            if reply.type != reply_type:
                problem = f"answered {proto.type_name(reply.type)} instead of {proto.type_name(reply_type)}"
                continue
            if reply_length is not None and len(reply.payload) != reply_length:
                self.stats.corrupted_replies += 1
                problem = f"{proto.type_name(reply_type)} of {len(reply.payload)} bytes, expected {reply_length}"
                continue
            return reply, received_at
        counters = self.parser.counters
        raise DeviceError(f"{self.describe()}: {name} failed after {attempts} attempt(s), last problem: "
                          f"{problem} (so far {counters.crc_errors} CRC failures, {counters.length_errors} "
                          f"bad lengths, {counters.truncated} truncated frames, "
                          f"{counters.bytes_discarded} garbage bytes)")

    def _write(self, frame: bytes) -> None:
        try:
            self._open_port().write(frame)
        except OSError as exc:  # pyserial's SerialException and SerialTimeoutException are OSErrors
            self._fail("write", exc)

    def _await_reply(self, seq: int, deadline: float) -> tuple[proto.Frame | None, float, str]:
        received_at = time.monotonic()
        while True:
            expired = time.monotonic() >= deadline
            # Past the deadline, one last look at what already arrived (a starved process may
            # wake late with the reply sitting in the OS buffer), without waiting for more.
            data = self._read(wait=not expired)
            if data:
                received_at = time.monotonic()
                reply, rejected = self._match(self.parser.feed(data), seq)
                if reply is not None:
                    return reply, received_at, ""
                if rejected:
                    # Most likely our reply was damaged: ask again now, not after the timeout.
                    self.stats.corrupted_replies += 1
                    return None, 0.0, "corrupted reply (CRC or length check failed)"
            if expired:
                # If the line has gone quiet, nothing will complete the partial frame held back:
                # drop it and look behind it, where a false start of frame may hide our reply.
                # (While bytes still flow it may be a real frame that is merely late.)
                quiet = time.monotonic() - received_at >= QUIET_LINE_S
                reply, _ = self._match(self.parser.abandon_partial() if self.parser.pending and quiet else [], seq)
                if reply is not None:
                    return reply, received_at, ""  # complete since the last read
                self.stats.timeouts += 1
                return None, 0.0, f"no reply within {self.timeout_s} s"

    def _read(self, wait: bool) -> bytes:
        """What has arrived; if nothing has and `wait`, wait up to the port's short timeout."""
        try:
            port = self._open_port()
            waiting = port.in_waiting
            return port.read(waiting) if waiting else port.read(1) if wait else b""
        except OSError as exc:
            self._fail("read", exc)

    def _match(self, items: list, seq: int) -> tuple[proto.Frame | None, bool]:
        """The reply to request `seq` among parsed items, and whether any item was rejected."""
        rejected = False
        for item in items:
            if isinstance(item, proto.FrameError):
                rejected = True
            elif item.seq == seq and item.type & 0x80:
                return item, rejected
            else:
                self.stats.stale_replies += 1
        return None, rejected

    def _open_port(self):
        if self._port is None:
            raise DeviceError(f"{self.describe()}: the port is not open")
        return self._port

    def _fail(self, action: str, exc: Exception) -> NoReturn:
        self.broken = f"{action} error ({exc})"
        self.close()
        raise DeviceError(f"{self.describe()}: {self.broken}; the port disappeared or the arm was "
                          f"unplugged or powered off") from exc
