"""The supervisor: a thread that fails stops every thread, even when halting the arm itself fails
(the main thread then sees the failure instead of waiting for steps forever); the first failure
kept; waiting for a signal until a deadline and joining within one shared timeout, on a clock of
the test's; shutdown's steps each run whatever the one before raised."""

import logging

import pytest

from uvs_core.errors import DeviceError, ExitCode, RunAborted
from uvs_core.runtime.realtime.supervisor import JOIN_TIMEOUT_S, POLL_S, StageThreadFailed, ThreadSupervisor


@pytest.mark.filterwarnings("ignore::pytest.PytestUnhandledThreadExceptionWarning")  # the halt's error, on purpose
def test_a_failure_stops_the_threads_even_when_the_halt_raises():
    def broken_halt():
        raise RuntimeError("the simulator is gone")

    supervisor = ThreadSupervisor(on_failure=broken_halt)

    def worker():
        raise ValueError("a stage failed")

    supervisor.spawn("features", worker)
    assert supervisor.stop.wait(5.0)
    supervisor.join()
    assert supervisor.failure is not None and supervisor.failure[0] == "features"
    with pytest.raises(StageThreadFailed, match="features thread failed: ValueError: a stage failed"):
        supervisor.raise_failure()


class Clock:
    """A wall clock of the test's: `step` s later at every reading."""

    def __init__(self, step: float = 0.0):
        self.t, self.step = 100.0, step

    def __call__(self) -> float:
        self.t += self.step
        return self.t


class SilentSignal:
    """A signal nothing is published on, answering wait_newer at once (no wall time spent)."""

    def __init__(self, newer_after: int | None = None):
        self.calls, self.newer_after = 0, newer_after

    def latest_seq(self) -> int:
        return 7

    def wait_newer(self, seq, timeout_s):
        assert seq == 7 and timeout_s == POLL_S
        self.calls += 1
        return "newer" if self.newer_after is not None and self.calls > self.newer_after else None


def test_await_newer_is_true_once_the_signal_has_a_newer_value():
    supervisor = ThreadSupervisor(on_failure=lambda: None, clock=Clock(step=0.1))
    signal = SilentSignal(newer_after=3)
    assert supervisor.await_newer(signal, "features", timeout_s=5.0) is True  # type: ignore[arg-type]
    assert signal.calls == 4


def test_await_newer_gives_up_past_its_timeout_naming_what_it_waited_for():
    clock = Clock(step=1.0)
    supervisor = ThreadSupervisor(on_failure=lambda: None, clock=clock)
    signal = SilentSignal()
    with pytest.raises(DeviceError, match=r"^realtime: no joint state within 3 s$"):
        supervisor.await_newer(signal, "joint state", timeout_s=3.0)  # type: ignore[arg-type]
    # the deadline read at 101 s is 104 s: the readings at 102, 103 and 104 s wait on (at it is
    # not past it), 105 s gives up
    assert signal.calls == 4 and clock.t == 105.0


def test_await_newer_is_false_when_the_threads_were_stopped_even_past_the_timeout():
    supervisor = ThreadSupervisor(on_failure=lambda: None, clock=Clock(step=10.0))
    supervisor.stop.set()
    assert supervisor.await_newer(SilentSignal(), "features", timeout_s=1.0) is False  # type: ignore[arg-type]


class FakeThread:
    def __init__(self, name: str, stops: bool):
        self.name, self.stops, self.timeouts = name, stops, []

    def join(self, timeout):
        self.timeouts.append(timeout)

    def is_alive(self) -> bool:
        return not self.stops


def test_join_shares_one_timeout_and_lists_each_thread_that_did_not_stop_once(caplog):
    clock = Clock(step=4.0)  # each reading 4 s on: the deadline is JOIN_TIMEOUT_S after the first
    supervisor = ThreadSupervisor(on_failure=lambda: None, clock=clock)
    first, stuck, last = FakeThread("uvs-a", True), FakeThread("uvs-stuck", False), FakeThread("uvs-c", True)
    supervisor.threads = [first, stuck, last]  # type: ignore[list-item]
    with caplog.at_level(logging.ERROR, logger="uvs"):
        supervisor.join()
        supervisor.join()
    assert first.timeouts == [JOIN_TIMEOUT_S - 4.0, JOIN_TIMEOUT_S - 4.0]
    assert stuck.timeouts == [JOIN_TIMEOUT_S - 8.0] * 2 and last.timeouts == [0.0, 0.0]  # never negative
    assert supervisor.not_joined == ["uvs-stuck"]
    assert [r.getMessage() for r in caplog.records] == [
        f"realtime: thread uvs-stuck did not stop within {JOIN_TIMEOUT_S:.0f} s"]


def test_spawned_threads_are_named_daemons_and_restart_forgets_them():
    supervisor = ThreadSupervisor(on_failure=lambda: None)
    done = []
    supervisor.spawn("estimator", done.append, 1)
    supervisor.join()
    thread, = supervisor.threads
    assert thread.name == "uvs-estimator" and thread.daemon and done == [1] and supervisor.failure is None
    supervisor.stop.set()
    supervisor.restart()
    assert supervisor.threads == [] and not supervisor.stop.is_set()


def test_the_first_failure_is_kept_and_a_run_aborted_is_raised_as_it_is():
    halts = []
    supervisor = ThreadSupervisor(on_failure=lambda: halts.append("halt"))
    assert supervisor.failed_thread is None
    aborted = RunAborted("the arm reported a fault", exit_code=ExitCode.STAGE_FAILED)
    supervisor._fail("arm", aborted)
    supervisor._fail("camera", ValueError("later"))
    assert supervisor.failed_thread == "arm" and halts == ["halt", "halt"] and supervisor.stop.is_set()
    with pytest.raises(RunAborted) as caught:
        supervisor.raise_failure()
    assert caught.value is aborted
    ThreadSupervisor(on_failure=lambda: None).raise_failure()  # no failure: nothing raised


def test_shutdown_runs_every_step_and_returns_the_first_error():
    supervisor = ThreadSupervisor(on_failure=lambda: None)
    ran = []

    def halt():
        ran.append("halt")
        raise KeyboardInterrupt("second Ctrl-C")

    def after_join():
        ran.append("after")
        raise RuntimeError("recorder")

    late = supervisor.shutdown(halt, after_join)
    assert ran == ["halt", "after"] and supervisor.stop.is_set()
    assert isinstance(late, KeyboardInterrupt) and str(late) == "second Ctrl-C"
    assert supervisor.shutdown(lambda: None, lambda: None) is None


def test_a_thread_failure_names_its_thread_and_exits_as_a_stage_failure():
    failure = StageThreadFailed("estimator", ValueError("singular"))
    assert failure.thread == "estimator" and failure.exit_code == ExitCode.STAGE_FAILED
    assert str(failure) == "estimator thread failed: ValueError: singular"
