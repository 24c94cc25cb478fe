"""The supervisor's failure path: a thread that fails stops every thread, even when halting the
arm itself fails (the main thread then sees the failure instead of waiting for steps forever)."""

import pytest

from uvs_core.runtime.realtime.supervisor import StageThreadFailed, ThreadSupervisor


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
