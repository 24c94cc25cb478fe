"""The arm emulator's end of a pseudo-terminal (hosts open `path` as if it were a serial port),
and the byte time of the serial line it stands in for."""

from __future__ import annotations

import os
import time
import tty


class PseudoTerminal:
    def __init__(self):
        self.master, slave = os.openpty()
        # Raw mode from the start: with the default echo the arm would read its own replies back.
        tty.setraw(slave)
        # Holding the slave open keeps the master readable (no EIO) while no host is connected,
        # and across host reconnects.
        self._slave: int | None = slave
        self.path = os.ttyname(slave)
        os.set_blocking(self.master, False)  # a host that stops reading must not block the arm
        self.bytes_overflowed = 0  # lost because the host did not read and the pty buffer was full

    @property
    def is_open(self) -> bool:
        return self._slave is not None

    def read(self) -> bytes:
        try:
            return os.read(self.master, 4096)
        except BlockingIOError:
            return b""

    def write(self, data: bytes) -> None:
        try:
            written = os.write(self.master, data)
        except BlockingIOError:
            written = 0
        self.bytes_overflowed += len(data) - written

    def close(self) -> None:
        """Close both ends: the path disappears and a host's open port fails on its next use."""
        if self._slave is None:
            return
        for fd in (self.master, self._slave):
            try:
                os.close(fd)
            except OSError:
                pass
        self._slave = None


class LineTiming:
    """Holds frames back for the time their bytes take on a real 8N1 line at `baudrate`: a pty
    moves bytes instantly, whatever baud rate the host configures. baudrate None: no delay."""

    def __init__(self, baudrate: int | None):
        self.baudrate = baudrate
        self._receive_line_free = 0.0

    def duration(self, n_bytes: int) -> float:
        return n_bytes * 10 / self.baudrate if self.baudrate else 0.0  # 10 bits a byte

    def wait_received(self, n_bytes: int, arrived: float) -> None:
        """The host wrote the whole frame at once; its last byte would only reach a real arm
        n_bytes byte times after the line was free."""
        if self.baudrate:
            self._receive_line_free = max(self._receive_line_free, arrived) + self.duration(n_bytes)
            _sleep_until(self._receive_line_free)

    def wait_sent(self, n_bytes: int) -> None:
        if self.baudrate:
            _sleep_until(time.monotonic() + self.duration(n_bytes))


def _sleep_until(deadline: float) -> None:
    remaining = deadline - time.monotonic()
    if remaining > 0:
        time.sleep(remaining)
