"""Payloads of the serial arm protocol, version 1 (docs/serial-protocol.md): pure functions.

All multi-byte values are little-endian; joint values are float32, rad and rad/s.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

import numpy as np

from .protocol import MAX_JOINTS, PROTOCOL_VERSION

# NACK error codes.
BAD_CRC = 1
BAD_LENGTH = 2
UNKNOWN_TYPE = 3
OUT_OF_RANGE = 4
WATCHDOG_TRIPPED = 5
NOT_READY = 6
UNSUPPORTED_VERSION = 7

ERROR_DESCRIPTIONS = {
    BAD_CRC: "the arm received a corrupted frame (CRC mismatch)",
    BAD_LENGTH: "payload length does not fit the message type",
    UNKNOWN_TYPE: "the arm does not know this message type",
    OUT_OF_RANGE: "a value is non-finite or beyond the arm's limits",
    WATCHDOG_TRIPPED: "the arm stopped itself because its watchdog tripped; send STOP to re-enable motion",
    NOT_READY: "the arm needs a HELLO before motion commands",
    UNSUPPORTED_VERSION: "the arm does not speak the requested protocol version",
}

# STATE flags.
FLAG_WATCHDOG_TRIPPED = 0x01
FLAG_AT_POSITION_LIMIT = 0x02

_LE_F32 = np.dtype("<f4")


class MessageError(ValueError):
    """A payload that does not decode as the message it claims to be."""


def describe_error(code: int) -> str:
    return ERROR_DESCRIPTIONS.get(code, f"error code {code}")


def _floats(payload: bytes, offset: int, count: int) -> np.ndarray:
    return np.frombuffer(payload, dtype=_LE_F32, count=count, offset=offset).astype(float)


def _expect_length(payload: bytes, expected: int, what: str) -> None:
    if len(payload) != expected:
        raise MessageError(f"{what} payload has {len(payload)} bytes, expected {expected}")


def encode_hello(version: int = PROTOCOL_VERSION) -> bytes:
    return bytes((version,))


@dataclass(frozen=True)
class HelloInfo:
    """What the arm says about itself: limits in rad and rad/s, shape (n_joints,)."""

    version: int
    n_joints: int
    watchdog_s: float
    q_min: np.ndarray
    q_max: np.ndarray
    v_max: np.ndarray


def encode_hello_reply(info: HelloInfo) -> bytes:
    head = struct.pack("<BBH", info.version, info.n_joints, round(info.watchdog_s * 1000))
    arrays = (np.asarray(a, dtype=_LE_F32).tobytes() for a in (info.q_min, info.q_max, info.v_max))
    return head + b"".join(arrays)


def decode_hello_reply(payload: bytes) -> HelloInfo:
    if len(payload) < 4:
        raise MessageError(f"HELLO_REPLY payload has {len(payload)} bytes, expected at least 4")
    version, n, watchdog_ms = struct.unpack_from("<BBH", payload)
    if not 1 <= n <= MAX_JOINTS:
        raise MessageError(f"HELLO_REPLY reports {n} joints, the protocol allows 1 to {MAX_JOINTS}")
    _expect_length(payload, 4 + 12 * n, "HELLO_REPLY")
    return HelloInfo(version, n, watchdog_ms / 1000, _floats(payload, 4, n),
                     _floats(payload, 4 + 4 * n, n), _floats(payload, 4 + 8 * n, n))


def encode_velocity(u: np.ndarray) -> bytes:
    return np.asarray(u, dtype=_LE_F32).tobytes()


def decode_velocity(payload: bytes, n_joints: int) -> np.ndarray:
    _expect_length(payload, 4 * n_joints, "SET_VELOCITY")
    return _floats(payload, 0, n_joints)


@dataclass(frozen=True)
class StateReport:
    """device_time_us: the arm's clock, microseconds, wraps at 2**32; q (n,) rad; q_dot (n,) rad/s."""

    device_time_us: int
    flags: int
    q: np.ndarray
    q_dot: np.ndarray

    @property
    def watchdog_tripped(self) -> bool:
        return bool(self.flags & FLAG_WATCHDOG_TRIPPED)


def encode_state(state: StateReport) -> bytes:
    head = struct.pack("<IB", state.device_time_us & 0xFFFFFFFF, state.flags)
    return head + encode_velocity(state.q) + encode_velocity(state.q_dot)


def decode_state(payload: bytes, n_joints: int) -> StateReport:
    _expect_length(payload, 5 + 8 * n_joints, "STATE")
    time_us, flags = struct.unpack_from("<IB", payload)
    return StateReport(time_us, flags, _floats(payload, 5, n_joints), _floats(payload, 5 + 4 * n_joints, n_joints))


def encode_ack(request_type: int) -> bytes:
    return bytes((request_type,))


def decode_ack(payload: bytes) -> int:
    _expect_length(payload, 1, "ACK")
    return payload[0]


def encode_nack(request_type: int, code: int) -> bytes:
    return bytes((request_type, code))


def decode_nack(payload: bytes) -> tuple[int, int]:
    """Return (request type, error code)."""
    _expect_length(payload, 2, "NACK")
    return payload[0], payload[1]
