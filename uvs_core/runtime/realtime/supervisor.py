"""Runs the realtime workers as threads: spawn, the first failure, join, shutdown.

A worker that raises stops every worker (one stop event) and calls `on_failure` at once from
its own thread (the main thread may be busy recording); the main thread raises the failure
once the workers are joined.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable

from ...errors import DeviceError, ExitCode, RunAborted
from .shared_state import Signal

log = logging.getLogger("uvs")

JOIN_TIMEOUT_S = 10.0  # all threads together; a camera read may block for a while
POLL_S = 0.05


class StageThreadFailed(RunAborted):
    """A realtime thread raised: the message names the thread and the error (the cause chains it)."""

    def __init__(self, thread: str, error: BaseException):
        super().__init__(f"{thread} thread failed: {type(error).__name__}: {error}", exit_code=ExitCode.STAGE_FAILED)
        self.thread = thread


class ThreadSupervisor:
    """`clock` is the wall clock of its deadlines (a test's own)."""

    def __init__(self, on_failure: Callable[[], None], clock: Callable[[], float] = time.perf_counter):
        self.on_failure, self.clock = on_failure, clock
        self.stop = threading.Event()
        self.failure: tuple[str, BaseException] | None = None
        self._failure_lock = threading.Lock()
        self.threads: list[threading.Thread] = []
        self.not_joined: list[str] = []

    @property
    def failed_thread(self) -> str | None:
        return self.failure[0] if self.failure is not None else None

    def restart(self) -> None:
        """Ready to spawn again once every thread has been joined (after a re-probe)."""
        self.stop.clear()
        self.threads = []

    def spawn(self, name: str, worker: Callable, *args) -> None:
        """Run worker(*args) in a daemon thread `uvs-<name>`."""
        def target():
            try:
                worker(*args)
            except BaseException as exc:  # noqa: BLE001 - every failure must reach the main thread
                self._fail(name, exc)

        thread = threading.Thread(target=target, name=f"uvs-{name}", daemon=True)
        self.threads.append(thread)
        thread.start()

    def _fail(self, name: str, error: BaseException) -> None:
        with self._failure_lock:
            if self.failure is None:
                self.failure = (name, error)
        try:
            self.on_failure()
        finally:  # the other threads stop and the main thread sees the failure, whatever on_failure did
            self.stop.set()

    def await_newer(self, signal: Signal, what: str, timeout_s: float) -> bool:
        """True once `signal` has a value newer than now; False if the threads were stopped
        meanwhile (a failure: raise_failure() raises it)."""
        deadline = self.clock() + timeout_s
        seen = signal.latest_seq()
        while signal.wait_newer(seen, POLL_S) is None:
            if self.stop.is_set():
                return False
            if self.clock() > deadline:
                raise DeviceError(f"realtime: no {what} within {timeout_s:.0f} s")
        return True

    def join(self) -> None:
        """Join every thread (JOIN_TIMEOUT_S for all together); those still running are logged
        and listed in not_joined."""
        deadline = self.clock() + JOIN_TIMEOUT_S
        for thread in self.threads:
            thread.join(max(0.0, deadline - self.clock()))
            if thread.is_alive() and thread.name not in self.not_joined:
                self.not_joined.append(thread.name)
                log.error("realtime: thread %s did not stop within %.0f s", thread.name, JOIN_TIMEOUT_S)

    def shutdown(self, halt: Callable[[], None], after_join: Callable[[], None]) -> BaseException | None:
        """Stop, halt, join, then `after_join`, each even if an earlier one raised (a second
        Ctrl-C): returns the first exception instead of letting it skip the rest."""
        late = None
        self.stop.set()
        for step in (halt, self.join, after_join):
            try:
                step()
            except BaseException as exc:  # noqa: BLE001
                late = late or exc
        return late

    def raise_failure(self) -> None:
        """Raise the first failure of a thread, if there was one."""
        if self.failure is None:
            return
        name, error = self.failure
        if isinstance(error, RunAborted):
            raise error
        raise StageThreadFailed(name, error) from error
