"""The realtime schedule's shared state: latest values with timestamps and sequence numbers,
never torn, and waiting for a newer value."""

import threading
import time

import numpy as np
import pytest

from uvs_core.records import Features, JointState
from uvs_core.runtime.realtime.shared_state import Signal, frozen
from uvs_core.runtime.servo import FeatureSample


def test_publish_gives_increasing_seq_and_keeps_timestamp():
    signal = Signal("x")
    assert signal.latest() is None
    first = signal.publish(1, timestamp=0.5)
    second = signal.publish(2, timestamp=0.7)
    assert (first.seq, second.seq) == (1, 2)
    assert signal.latest() is second and second.value == 2 and second.timestamp == 0.7
    assert second.published_at >= first.published_at


def test_published_arrays_are_read_only_copies():
    buffer = np.arange(8.0)
    record = Signal("f").publish(FeatureSample(Features(buffer, np.ones(4, bool), 0.0, 1),
                                               JointState(np.zeros(6), np.zeros(6), 0.0, 1)), 0.0)
    buffer[:] = -1.0  # a producer reusing its buffer must not change what readers hold
    published = record.value.features.f
    assert published.tolist() == list(np.arange(8.0))
    with pytest.raises(ValueError):
        published[0] = 3.0
    with pytest.raises(ValueError):
        record.value.joints.q[0] = 3.0


def test_frozen_walks_tuples_and_leaves_scalars():
    value = frozen((np.ones(2), "name", 3))
    assert isinstance(value, tuple) and not value[0].flags.writeable and value[1:] == ("name", 3)


def test_concurrent_reader_never_sees_a_torn_value():
    """Each value is a vector filled with its own index and published with that timestamp: a
    reader seeing a mix of two writes, or a timestamp that does not match, would be a torn read."""
    signal = Signal("joints")
    n, stop, problems, reads = 20000, threading.Event(), [], [0]
    buffer = np.zeros(64)

    def writer():
        for i in range(1, n + 1):
            buffer[:] = i  # reuse one buffer on purpose: publish must copy it
            signal.publish(JointState(buffer, buffer, float(i), i), timestamp=float(i))
        stop.set()

    def reader():
        last_seq = 0
        while not stop.is_set() or reads[0] == 0:
            record = signal.latest()
            if record is None:
                continue
            reads[0] += 1
            q = record.value.q
            if not (np.all(q == q[0]) and q[0] == record.timestamp == record.value.timestamp
                    and record.seq == record.value.seq and record.seq >= last_seq):
                problems.append((record.seq, record.timestamp, q.min(), q.max()))
            last_seq = record.seq

    threads = [threading.Thread(target=writer)] + [threading.Thread(target=reader) for _ in range(2)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join(30)
    assert not problems, problems[:5]
    assert reads[0] > 100
    assert signal.latest().seq == n


def test_wait_newer_returns_as_soon_as_a_newer_value_is_published():
    signal = Signal("estimate")
    signal.publish("old", 0.0)
    timer = threading.Timer(0.05, lambda: signal.publish("new", 1.0))
    started = time.perf_counter()
    timer.start()
    record = signal.wait_newer(1, timeout_s=2.0)
    waited = time.perf_counter() - started
    assert record is not None and record.value == "new" and record.seq == 2
    assert 0.04 < waited < 1.0


def test_wait_newer_returns_immediately_when_already_newer_and_none_on_timeout():
    signal = Signal("command")
    for value in range(3):
        signal.publish(value, float(value))
    assert signal.wait_newer(1, timeout_s=0.0).seq == 3
    started = time.perf_counter()
    assert signal.wait_newer(3, timeout_s=0.05) is None
    assert time.perf_counter() - started >= 0.05


def test_wait_newer_before_any_publish_times_out():
    assert Signal("frame").wait_newer(0, timeout_s=0.01) is None
