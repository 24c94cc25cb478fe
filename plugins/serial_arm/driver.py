"""SerialArm: an arm whose joint-velocity controller takes commands over a serial link
(protocol in docs/serial-protocol.md)."""

from __future__ import annotations

import logging
import math
import threading

import numpy as np
from pydantic import Field, field_validator, model_validator

from uvs_core.errors import DeviceError
from uvs_core.records import JointState, as_vector, clamp_preserving_direction
from uvs_core.resources import Resources
from uvs_core.stages import ArmDriver, StageConfig

from . import messages as msg
from . import protocol as proto
from .link import CommandRejected, SerialLink

log = logging.getLogger(__name__)


def float32_at_most(values: np.ndarray) -> np.ndarray:
    """The largest float32 values not above `values`: a command clamped to them stays within
    them once it is encoded as float32."""
    rounded = values.astype(np.float32)
    return np.where(rounded > values, np.nextafter(rounded, np.float32(0)), rounded).astype(float)


# Plausibility bounds on what an arm reports: beyond them the numbers are garbage, not an arm.
MAX_ABS_POSITION_LIMIT_RAD = 1000.0  # finite joint limits; a continuous joint reports +-inf
MAX_VELOCITY_LIMIT_RAD_S = 100.0
POSITION_SLACK_RAD = 0.5  # a joint may overshoot its range a little, not by more
SPEED_SLACK = 10.0  # measured |q_dot| beyond 10 x the joint's limit (+1 rad/s) is not a measurement


def hello_limits_problem(info: msg.HelloInfo) -> str | None:
    """What is wrong with the limits an arm reported, naming the field; None if they are sane."""
    for i in range(info.n_joints):
        low, high, speed = float(info.q_min[i]), float(info.q_max[i]), float(info.v_max[i])
        if not low < high:  # also when either is NaN
            return f"q_min[{i}] = {low}, q_max[{i}] = {high}: not a range"
        if any(math.isfinite(v) and abs(v) > MAX_ABS_POSITION_LIMIT_RAD for v in (low, high)):
            return f"q_min[{i}] = {low}, q_max[{i}] = {high}: beyond +-{MAX_ABS_POSITION_LIMIT_RAD:g} rad"
        if not (math.isfinite(speed) and 0 < speed <= MAX_VELOCITY_LIMIT_RAD_S):
            return f"v_max[{i}] = {speed}: not in (0, {MAX_VELOCITY_LIMIT_RAD_S:g}] rad/s"
    return None


def state_problem(report: msg.StateReport, info: msg.HelloInfo) -> str | None:
    """What is wrong with a joint state, naming the field; None if it is plausible for this arm."""
    for i in range(len(report.q)):
        q, q_dot = float(report.q[i]), float(report.q_dot[i])
        if not math.isfinite(q) or not info.q_min[i] - POSITION_SLACK_RAD <= q <= info.q_max[i] + POSITION_SLACK_RAD:
            return f"q[{i}] = {q} rad: outside the joint's range [{info.q_min[i]:g}, {info.q_max[i]:g}]"
        if not math.isfinite(q_dot) or abs(q_dot) > SPEED_SLACK * info.v_max[i] + 1.0:
            return f"q_dot[{i}] = {q_dot} rad/s: not a speed this joint (limit {info.v_max[i]:g}) can have"
    return None


class SerialArmConfig(StageConfig):
    port: str = Field(description="Serial device of the arm controller, e.g. /dev/ttyUSB0, or the "
                                  "path `uvs arm-emulator` prints.")
    baudrate: int = Field(default=115200, gt=0, description="Line speed, bit/s (8N1).")
    timeout_s: float = Field(default=0.1, gt=0, description="How long to wait for each reply before retrying, s.")
    retries: int = Field(default=2, ge=0, description="Extra attempts after a timeout or a corrupted frame "
                                                      "before a DeviceError.")
    connect_timeout_s: float = Field(default=2.0, gt=0, description="How long connect() keeps sending HELLO, s "
                                     "(boards that reset when the port opens take ~2 s to answer).")
    n_joints: int | None = Field(default=None, ge=1, le=proto.MAX_JOINTS, description="Expected joint count; "
                                 "connect() fails if the arm reports another. None: accept the arm's.")
    joint_velocity_limit_rad_s: float | list[float] | None = Field(default=
        None, description="Speed limit, rad/s: one for all joints or one per joint. Commands are scaled "
                          "down (direction kept) to this and to the arm's own limits. None: the arm's.")

    @field_validator("joint_velocity_limit_rad_s")
    @classmethod
    def _positive(cls, value):
        values = value if isinstance(value, list) else [value] if value is not None else []
        if not all(math.isfinite(v) and v > 0 for v in values) or (isinstance(value, list) and not value):
            raise ValueError(f"velocity limits must be finite and > 0, got {value}")
        return value

    @model_validator(mode="after")
    def _list_matches_joints(self):
        limit = self.joint_velocity_limit_rad_s
        if isinstance(limit, list) and self.n_joints is not None and len(limit) != self.n_joints:
            raise ValueError(f"joint_velocity_limit_rad_s has {len(limit)} entries for n_joints={self.n_joints}")
        return self


class SerialArm(ArmDriver[SerialArmConfig]):
    """An arm whose joint-velocity controller takes commands over a serial link (pyserial,
    protocol version 1 of docs/serial-protocol.md).

    Calls from several threads are serialised: each request and its reply hold a lock (the
    realtime schedule's arm thread commands the arm while a sapien_mirror_camera reads its state
    for each frame). connect() and close() are not meant to race with other calls."""

    name = "serial_arm"

    def __init__(self, config: SerialArmConfig | None = None):
        super().__init__(config)
        self._link: SerialLink | None = None
        self.device_info: msg.HelloInfo | None = None  # what the arm said in its HELLO_REPLY
        self.last_report: msg.StateReport | None = None  # with the device clock and flags
        self._limits: np.ndarray | None = None
        self._state_seq = 0
        self._exchange = threading.RLock()  # one request/reply exchange (and its bookkeeping) at a time

    # -- lifecycle ---------------------------------------------------------------------------

    def _connect(self, resources: Resources) -> None:
        c = self.config
        link = SerialLink(c.port, c.baudrate, c.timeout_s, c.retries)
        link.open()
        try:
            hello_attempts = max(c.retries, math.ceil(c.connect_timeout_s / c.timeout_s))
            reply, _ = link.request(proto.HELLO, msg.encode_hello(), proto.HELLO_REPLY, retries=hello_attempts)
            info = self._check_hello(link, reply)
        except BaseException:
            link.close()
            raise
        self._link, self.device_info = link, info
        self._limits = float32_at_most(np.minimum(info.v_max, self._configured_limits(info.n_joints)))

    def _check_hello(self, link: SerialLink, reply: proto.Frame) -> msg.HelloInfo:
        try:
            info = msg.decode_hello_reply(reply.payload)
        except msg.MessageError as exc:
            raise DeviceError(f"{link.describe()}: malformed HELLO_REPLY ({exc})") from exc
        if info.version != proto.PROTOCOL_VERSION:
            raise DeviceError(f"{link.describe()} speaks protocol version {info.version}; "
                              f"this driver speaks {proto.PROTOCOL_VERSION}")
        expected = self.config.n_joints
        limit = self.config.joint_velocity_limit_rad_s
        if expected is not None and info.n_joints != expected:
            raise DeviceError(f"{link.describe()} reports {info.n_joints} joints, the config says n_joints={expected}")
        if isinstance(limit, list) and len(limit) != info.n_joints:
            raise DeviceError(f"{link.describe()} reports {info.n_joints} joints, "
                              f"joint_velocity_limit_rad_s has {len(limit)} entries")
        problem = hello_limits_problem(info)
        if problem:
            raise DeviceError(f"{link.describe()}: HELLO_REPLY {problem}; refusing to drive an arm whose limits "
                              "make no sense")
        return info

    def _configured_limits(self, n: int) -> np.ndarray:
        limit = self.config.joint_velocity_limit_rad_s
        return np.full(n, np.inf) if limit is None else np.broadcast_to(np.asarray(limit, dtype=float), (n,)).copy()

    def _close(self) -> None:
        try:
            self.stop()
        except DeviceError as exc:
            watchdog_s = self._require_connected(self.device_info).watchdog_s  # set by a connect() that succeeded
            log.warning("%s; the arm's watchdog stops it after %.3f s without commands", exc, watchdog_s)
        finally:
            if self._link is not None:
                self._link.close()

    # -- ArmDriver ---------------------------------------------------------------------------

    @property
    def n_joints(self) -> int:
        if self.device_info is not None:
            return self.device_info.n_joints
        if self.config.n_joints is not None:
            return self.config.n_joints
        raise DeviceError(f"serial arm on {self.config.port}: joint count unknown before connect() "
                          f"(set n_joints to know it earlier)")

    @property
    def velocity_limits(self) -> np.ndarray:
        if self._limits is None:
            raise DeviceError(f"serial arm on {self.config.port}: velocity limits unknown before connect()")
        return self._limits.copy()

    @property
    def position_limits(self) -> np.ndarray:
        """The joint ranges the arm reported in its HELLO_REPLY, shape (n, 2), rad."""
        if self.device_info is None:
            raise DeviceError(f"serial arm on {self.config.port}: position limits unknown before connect()")
        return np.column_stack([self.device_info.q_min, self.device_info.q_max]).astype(float)

    @property
    def link_stats(self):
        """Retries, timeouts and the frame parser's counters (CRC failures, garbage bytes)."""
        link = self._require_link()
        return link.stats, link.parser.counters

    def read_state(self) -> JointState:
        with self._exchange:
            reply, received_at = self._request(proto.READ_STATE, b"")
            return self._joint_state(reply, received_at)

    def send_velocity(self, u: np.ndarray) -> np.ndarray:
        try:
            u = as_vector(u, self.n_joints, f"serial arm on {self.config.port}: velocity command")
        except ValueError:
            self._stop_quietly()  # the caller is confused; don't leave the last command running
            raise
        sent = clamp_preserving_direction(u, self.velocity_limits).astype(np.float32)
        with self._exchange:
            reply, received_at = self._request(proto.SET_VELOCITY, msg.encode_velocity(sent))
            self._joint_state(reply, received_at)
        return sent.astype(float)

    def stop(self) -> None:
        """Send STOP: zero velocity, and re-enable motion after a watchdog trip."""
        with self._exchange:
            self._require_link().request(proto.STOP, b"", proto.ACK, reply_length=1)

    # -- helpers -----------------------------------------------------------------------------

    @property
    def device_label(self) -> str:
        return f"serial arm on {self.config.port}"

    def _require_link(self) -> SerialLink:
        return self._require_connected(self._link)

    def _request(self, frame_type: int, payload: bytes) -> tuple[proto.Frame, float]:
        """A request answered with STATE; on failure, try to stop the arm before reporting it."""
        link = self._require_link()
        try:
            return link.request(frame_type, payload, proto.STATE, reply_length=5 + 8 * self.n_joints)
        except CommandRejected as exc:
            if exc.code != msg.WATCHDOG_TRIPPED:  # after a trip the arm is stopped; STOP would re-enable it
                self._stop_quietly()
            raise
        except DeviceError:
            self._stop_quietly()
            raise

    def _stop_quietly(self) -> None:
        """Best effort, one attempt: used on the way out of an error that is reported anyway."""
        link = self._link
        if link is None or link.broken is not None:
            return
        try:
            with self._exchange:
                link.request(proto.STOP, b"", proto.ACK, reply_length=1, retries=0)
        except DeviceError as exc:
            log.warning("%s (while stopping after an error)", exc)

    def _joint_state(self, reply: proto.Frame, received_at: float) -> JointState:
        report = msg.decode_state(reply.payload, self.n_joints)  # the link checked its length
        info = self._require_connected(self.device_info)  # set by connect() before any state is read
        problem = state_problem(report, info)
        if problem:
            raise DeviceError(f"{self._require_link().describe()}: STATE reply {problem} (CRC valid: the arm "
                              "itself reports it)")
        self.last_report = report
        self._state_seq += 1
        return JointState(report.q, report.q_dot, received_at, self._state_seq)

