"""The emulated arm controller: joint dynamics, limits, watchdog and the answer to each request.

No I/O and no clock of its own: the caller passes the time (seconds, time.monotonic()) so the
behaviour can be tested exactly.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import messages as msg
from . import protocol as proto


@dataclass(frozen=True)
class ArmSpec:
    n_joints: int = 6
    position_limit_rad: float = 3.0  # symmetric: q in [-limit, +limit]
    velocity_limit_rad_s: float = 1.0
    time_constant_s: float = 0.05  # q_dot follows the commanded velocity with this lag
    watchdog_s: float = 0.25
    initial_joints_rad: tuple[float, ...] | None = None  # where the arm is at power-on; None: all zero

    def __post_init__(self):
        if not 1 <= self.n_joints <= proto.MAX_JOINTS:
            raise ValueError(f"n_joints must be 1..{proto.MAX_JOINTS}, got {self.n_joints}")
        for name in ("position_limit_rad", "velocity_limit_rad_s", "time_constant_s", "watchdog_s"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)}")
        if self.initial_joints_rad is not None:
            q = np.asarray(self.initial_joints_rad, dtype=float)
            if q.shape != (self.n_joints,):
                raise ValueError(f"initial joints: expected {self.n_joints} values (one per joint), got {q.size}")
            if not np.all(np.abs(q) <= self.position_limit_rad):
                raise ValueError(f"initial joints {q.tolist()} outside the position limits "
                                 f"+-{self.position_limit_rad} rad")


class EmulatedArm:
    def __init__(self, spec: ArmSpec, now: float):
        self.spec = spec
        n = spec.n_joints
        # Limits as the arm reports them (float32), so its checks match what the host was told.
        self.q_max = np.full(n, spec.position_limit_rad, dtype=np.float32).astype(float)
        self.v_max = np.full(n, spec.velocity_limit_rad_s, dtype=np.float32).astype(float)
        self.q, self.q_dot, self.target = np.zeros(n), np.zeros(n), np.zeros(n)
        if spec.initial_joints_rad is not None:
            self.q = np.array(spec.initial_joints_rad, dtype=float)
        self.ready = False  # a HELLO was received
        self.armed = False  # the watchdog runs between a SET_VELOCITY and the next STOP or HELLO
        self.tripped = False  # latched until STOP or HELLO
        self.watchdog_trips = 0
        self.last_trip_after_s: float | None = None  # silence before the last trip was noticed
        self._start = self._time = self._last_valid = now

    # -- time ------------------------------------------------------------------------------

    def watchdog_deadline(self) -> float | None:
        return self._last_valid + self.spec.watchdog_s if self.armed and not self.tripped else None

    def advance(self, now: float) -> None:
        """Integrate the dynamics up to `now`, tripping the watchdog if its deadline passed."""
        dt = now - self._time
        if dt > 0:
            # Exact solution of q_ddot = (target - q_dot) / tau over dt at constant target.
            decay = np.exp(-dt / self.spec.time_constant_s)
            lag = self.q_dot - self.target
            self.q = self.q + self.target * dt + lag * self.spec.time_constant_s * (1 - decay)
            self.q_dot = self.target + lag * decay
            self._apply_position_limits()
            self._time = now
        deadline = self.watchdog_deadline()
        if deadline is not None and now >= deadline:
            self.tripped = True
            self.target = np.zeros(self.spec.n_joints)
            self.watchdog_trips += 1
            self.last_trip_after_s = now - self._last_valid

    def _apply_position_limits(self) -> None:
        low, high = self.q < -self.q_max, self.q > self.q_max
        self.q = np.clip(self.q, -self.q_max, self.q_max)
        self.q_dot[(low & (self.q_dot < 0)) | (high & (self.q_dot > 0))] = 0.0

    def state(self) -> msg.StateReport:
        flags = msg.FLAG_WATCHDOG_TRIPPED if self.tripped else 0
        if np.any(np.abs(self.q) >= self.q_max):
            flags |= msg.FLAG_AT_POSITION_LIMIT
        time_us = int((self._time - self._start) * 1e6)
        return msg.StateReport(time_us, flags, self.q.copy(), self.q_dot.copy())

    # -- requests --------------------------------------------------------------------------

    def handle(self, item: proto.Frame | proto.FrameError, now: float) -> bytes:
        """Answer one parsed frame (or rejected candidate) with the encoded reply frame."""
        self.advance(now)
        if isinstance(item, proto.FrameError):
            code = msg.BAD_CRC if item.kind == "crc" else msg.BAD_LENGTH
            return proto.encode_frame(proto.NACK, item.seq, msg.encode_nack(item.type, code))
        self._last_valid = now  # any frame that passed its CRC shows the host is alive
        reply_type, payload = self._answer(item)
        return proto.encode_frame(reply_type, item.seq, payload)

    def _answer(self, frame: proto.Frame) -> tuple[int, bytes]:
        def nack(code):
            return proto.NACK, msg.encode_nack(frame.type, code)

        n, size = self.spec.n_joints, len(frame.payload)
        expected = {proto.HELLO: 1, proto.SET_VELOCITY: 4 * n}.get(frame.type, 0)
        if frame.type not in (proto.HELLO, proto.SET_VELOCITY, proto.READ_STATE, proto.STOP, proto.HEARTBEAT):
            return nack(msg.UNKNOWN_TYPE)
        if size != expected:
            return nack(msg.BAD_LENGTH)
        if frame.type == proto.HELLO:
            if frame.payload[0] != proto.PROTOCOL_VERSION:
                return nack(msg.UNSUPPORTED_VERSION)
            self.ready, self.armed, self.tripped = True, False, False
            self.target = np.zeros(n)
            info = msg.HelloInfo(proto.PROTOCOL_VERSION, n, self.spec.watchdog_s, -self.q_max, self.q_max, self.v_max)
            return proto.HELLO_REPLY, msg.encode_hello_reply(info)
        if frame.type == proto.SET_VELOCITY:
            velocity = msg.decode_velocity(frame.payload, n)
            if not self.ready:
                return nack(msg.NOT_READY)
            if self.tripped:
                return nack(msg.WATCHDOG_TRIPPED)
            if not (np.all(np.isfinite(velocity)) and np.all(np.abs(velocity) <= self.v_max)):
                return nack(msg.OUT_OF_RANGE)
            self.target, self.armed = velocity, True
            return proto.STATE, msg.encode_state(self.state())
        if frame.type == proto.READ_STATE:
            return proto.STATE, msg.encode_state(self.state())
        if frame.type == proto.STOP:
            self.target = np.zeros(n)
            self.armed, self.tripped = False, False
        return proto.ACK, msg.encode_ack(frame.type)
