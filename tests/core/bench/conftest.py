"""Fixtures of the bench tests that run `uvs bench` on the kinematic test world (bench_fakes.py)."""

from __future__ import annotations

import signal

import pytest
from bench_fakes import Clock, Plugin

from uvs_core.bench import command, report
from uvs_core.host import PluginHost


@pytest.fixture
def host() -> PluginHost:
    host = PluginHost(discover="builtin", disabled=set())
    host.register(Plugin(), "bench_test_world")
    return host


@pytest.fixture
def no_figures(monkeypatch):
    """The report's figures are test_report_figures.py's to check: drawn by every bench call, they
    would only cost two seconds a call (and a mutation run minutes)."""
    monkeypatch.setattr(report, "plot_report", lambda rows, out, provenance=(): [])
    monkeypatch.setattr(report, "plot_summary", lambda tables, target, provenance=(): target)


@pytest.fixture
def keep_sigterm():
    previous = signal.getsignal(signal.SIGTERM)  # cmd_bench installs its own handler
    yield
    signal.signal(signal.SIGTERM, previous)


@pytest.fixture
def clock(monkeypatch):
    """The progress line's clock, set by the test."""
    fake = Clock(100.0)
    monkeypatch.setattr(command.time, "perf_counter", fake)
    return fake
