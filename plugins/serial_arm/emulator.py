"""A software arm on a pseudo-terminal that speaks the serial arm protocol, with fault injection.

    with ArmEmulator(ArmSpec(n_joints=6), Faults(corrupt_p=0.01)) as emulator:   # in a thread
        arm = SerialArm.from_options(port=emulator.port)

`serve_forever()` runs it in the foreground instead (the `uvs arm-emulator` command).
"""

from __future__ import annotations

import os
import select
import threading
import time
from dataclasses import dataclass

import numpy as np

from . import protocol as proto
from .arm_model import ArmSpec, EmulatedArm
from .faults import FaultInjector, Faults
from .pty_port import LineTiming, PseudoTerminal

# An incomplete frame is dropped after the line has been quiet this long (100+ byte times at
# 115200 baud), so a corrupted length byte cannot hold back the requests behind it for ever.
IDLE_ABANDON_S = 0.02


@dataclass(frozen=True)
class EmulatorCounters:
    frames_ok: int  # requests that passed their CRC
    crc_failures: int
    length_errors: int
    truncated: int  # incomplete frames abandoned after the line went quiet
    bytes_discarded: int  # garbage skipped while looking for a start of frame
    requests_by_type: dict[str, int]
    replies_sent: int
    nacks_sent: int
    replies_corrupted: int  # injected
    bytes_dropped: int  # injected
    bytes_overflowed: int  # the host did not read them in time
    watchdog_trips: int
    last_trip_after_s: float | None  # silence on the line before the last trip was noticed


class ArmEmulator:
    """baudrate: when set, each frame is held back for the time its bytes take on a real 8N1 line
    at that rate (see LineTiming); None: as fast as the pty goes."""

    def __init__(self, spec: ArmSpec = ArmSpec(), faults: Faults = Faults(), baudrate: int | None = None):
        self.spec = spec
        self._line = LineTiming(baudrate)
        self.mute_replies = False  # receive and obey, but send nothing (a dead TX line)
        self._arm = EmulatedArm(spec, time.monotonic())
        self._parser = proto.FrameParser()
        self._injector = FaultInjector(faults)
        self._requests_by_type: dict[str, int] = {}
        self._replies_sent = self._nacks_sent = 0
        self._lock = threading.Lock()  # guards the arm, the counters and the pty
        self._pty: PseudoTerminal | None = None
        self._wake_r, self._wake_w = os.pipe()
        self._stopping = threading.Event()
        self._unplug = threading.Event()
        self._thread: threading.Thread | None = None
        self._last_rx = 0.0

    @property
    def port(self) -> str | None:
        """The path a host opens, e.g. /dev/pts/3."""
        return self._pty.path if self._pty else None

    # -- lifecycle ---------------------------------------------------------------------------

    def open(self) -> str:
        self._pty = PseudoTerminal()
        self._opened_at = time.monotonic()
        return self._pty.path

    def start(self) -> "ArmEmulator":
        if self._pty is None:
            self.open()
        self._thread = threading.Thread(target=self.serve_forever, name="arm-emulator", daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        """Stop the loop and close the pty; safe to call twice."""
        if self._stopping.is_set():
            return
        self._stopping.set()
        self._wake_and_join()
        self._close_pty()
        os.close(self._wake_r)
        os.close(self._wake_w)

    def disconnect(self) -> None:
        """Close the pty now, as if the cable were pulled: the host's port stops working."""
        if self._thread is not None and self._thread.is_alive():
            # Let the loop close it: closing an fd another thread selects on could let a newly
            # opened file reuse its number under the loop.
            self._unplug.set()
            self._wake_and_join()
        else:
            self._close_pty()

    def _wake_and_join(self) -> None:
        try:
            os.write(self._wake_w, b"x")
        except OSError:
            pass  # stopped already
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout=2.0)

    def __enter__(self) -> "ArmEmulator":
        return self.start()

    def __exit__(self, *exc_info) -> None:
        self.stop()

    # -- inspection and injection ----------------------------------------------------------

    def counters(self) -> EmulatorCounters:
        with self._lock:
            parsed, arm, injected = self._parser.counters, self._arm, self._injector
            return EmulatorCounters(
                parsed.frames_ok, parsed.crc_errors, parsed.length_errors, parsed.truncated, parsed.bytes_discarded,
                dict(self._requests_by_type), self._replies_sent, self._nacks_sent, injected.replies_corrupted,
                injected.bytes_dropped, self._pty.bytes_overflowed if self._pty else 0,
                arm.watchdog_trips, arm.last_trip_after_s)

    def joint_state(self):
        """The arm's StateReport now."""
        with self._lock:
            self._arm.advance(time.monotonic())
            return self._arm.state()

    def commanded_velocity(self) -> np.ndarray:
        with self._lock:
            return self._arm.target.copy()

    @property
    def faults(self) -> Faults:
        return self._injector.faults

    @faults.setter
    def faults(self, faults: Faults) -> None:
        """Change the injected faults while running (the counts carry on)."""
        self._injector.faults = faults

    def inject(self, data: bytes) -> None:
        """Send raw bytes (garbage, partial frames) to the host."""
        with self._lock:
            if self._pty is None:
                raise RuntimeError("the emulator is not open: call open() or start() first")
            self._pty.write(data)

    # -- the loop ----------------------------------------------------------------------------

    def serve_forever(self) -> None:
        if self._pty is None:
            self.open()
        pty = self._pty
        assert pty is not None, "open() creates it"
        planned = self.faults.disconnect_after_s
        while not self._stopping.is_set():
            now = time.monotonic()
            if self._unplug.is_set() or (planned is not None and now - self._opened_at >= planned):
                self._close_pty()
                return
            readable, _, _ = select.select([pty.master, self._wake_r], [], [], self._wait_s(now))
            if self._wake_r in readable:
                os.read(self._wake_r, 64)
            data = pty.read() if pty.master in readable else b""
            now = time.monotonic()
            with self._lock:
                if data:
                    self._last_rx = now
                    items = self._parser.feed(data)
                elif self._parser.pending and now - self._last_rx >= IDLE_ABANDON_S:
                    items = self._parser.abandon_partial()  # the rest of that frame is not coming
                else:
                    items = []
            self._answer(items, now)
            with self._lock:
                self._arm.advance(time.monotonic())

    def _wait_s(self, now: float) -> float:
        """Sleep no longer than until the watchdog or the planned disconnect is due."""
        idle_check = IDLE_ABANDON_S if self._parser.pending else 0.1
        wakeups = [now + idle_check, self._arm.watchdog_deadline() or now + 0.1]
        if self.faults.disconnect_after_s is not None:
            wakeups.append(self._opened_at + self.faults.disconnect_after_s)
        return max(0.0, min(wakeups) - now)

    def _answer(self, items: list, arrived: float) -> None:
        for item in items:
            size = proto.HEADER_SIZE + proto.CRC_SIZE + (len(item.payload) if isinstance(item, proto.Frame) else 0)
            self._line.wait_received(size, arrived)
            with self._lock:
                reply = self._arm.handle(item, time.monotonic())
                if isinstance(item, proto.Frame):
                    name = proto.type_name(item.type)
                    self._requests_by_type[name] = self._requests_by_type.get(name, 0) + 1
            if not self.mute_replies:
                self._send(reply)

    def _send(self, frame: bytes) -> None:
        if self.faults.delay_s:
            time.sleep(self.faults.delay_s)
        wire = self._injector.damage(frame)
        self._line.wait_sent(len(frame))
        with self._lock:
            if self._pty is not None and self._pty.is_open:
                self._pty.write(wire)
                self._replies_sent += 1
                self._nacks_sent += frame[3] == proto.NACK

    def _close_pty(self) -> None:
        with self._lock:
            if self._pty is not None:
                self._pty.close()

