"""Fixed-period ticks: absolute releases, counted deadline misses, prompt stop."""

import threading
import time

import numpy as np
import pytest

from uvs_core.runtime.realtime.periodic import PeriodicTicker, ThreadStats, next_slot, sleep_until


def test_ticks_follow_the_grid_and_count_overruns_as_misses():
    period, stop = 0.01, threading.Event()
    stats = ThreadStats("t", period)
    ticker = PeriodicTicker(stats, stop, spin_s=0.001, epoch=time.perf_counter(), phase_s=0.003)
    for k, started in enumerate(ticker):
        if k in (10, 20):
            time.sleep(0.025)  # overrun: past the next release
        ticker.done(started, worked=k % 2 == 0)
        if k == 40:
            stop.set()
    summary = stats.summary()
    assert summary["ticks"] == 41
    assert summary["deadline_misses"] >= 2
    assert summary["idle_ticks"] == 20 and len(stats.compute) == 21
    starts = np.asarray(stats.starts)
    for k in (10, 20):  # the late tick's successor starts at once; the one after keeps the period
        assert starts[k + 1] - starts[k] >= 0.025
        assert starts[k + 2] - starts[k + 1] >= period * 0.9
    assert starts[0] >= ticker.epoch + ticker.phase_s  # the first tick waits for its slot on the grid


def test_next_slot_is_the_first_grid_release_not_before_now():
    assert next_slot(1.0, 0.5, 0.1) == 1.0
    assert next_slot(1.0, 1.0, 0.1) == 1.0
    assert next_slot(1.0, 1.25, 0.1) == pytest.approx(1.3)
    assert next_slot(1.0, 1.3 - 1e-12, 0.1) == pytest.approx(1.3)


def test_sleep_until_returns_false_as_soon_as_stopped():
    stop = threading.Event()
    threading.Timer(0.02, stop.set).start()
    started = time.perf_counter()
    assert sleep_until(started + 5.0, stop) is False
    assert time.perf_counter() - started < 1.0


def test_while_waiting_is_called_until_each_release_instead_of_sleeping():
    period, stop = 0.01, threading.Event()
    stats = ThreadStats("arm", period)
    ticker = PeriodicTicker(stats, stop, epoch=time.perf_counter())
    deadlines = []

    def while_waiting(deadline: float) -> None:
        deadlines.append(deadline)
        time.sleep(max(0.0, min(0.003, deadline - time.perf_counter())))

    for k, started in enumerate(ticker.ticks(while_waiting)):
        assert not deadlines or started >= deadlines[-1]  # a tick starts only once its release has come
        if k == 5:
            time.sleep(0.025)  # overrun: a deadline miss, as without while_waiting
        if k == 10:
            stop.set()
    assert stats.summary()["ticks"] == 11 and stats.deadline_misses >= 1
    assert len(set(deadlines)) >= 10  # called for every release it waited for
