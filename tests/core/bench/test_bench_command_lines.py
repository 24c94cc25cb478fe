"""What `uvs bench` says and returns on each path, with a fake engine (no trial runs): the header
line, the progress line (on a clock the test sets), an interrupt by Ctrl-C or by SIGTERM, the
Ray start-up line, `--only`, `uvs bench report`, and a report that leaves out rows of another
spec still in the results file."""

from __future__ import annotations

import argparse
import io
import signal

import pytest
from bench_fakes import FakeEngine, bench, write_suite

from uvs_core.bench import command
from uvs_core.bench.command import BenchProgress, _duration
from uvs_core.bench.results import read_results
from uvs_core.errors import ExitCode, UvsError

pytestmark = pytest.mark.usefixtures("no_figures", "keep_sigterm")


def test_the_progress_line_every_ten_seconds_and_at_the_end(clock):
    stream = io.StringIO()
    progress = BenchProgress(4, stream)
    for at, row in ((101.0, {"key": "a/s/0", "status": "ok", "success": True}),
                    (105.0, {"key": "a/s/1", "status": "ok", "success": False}),  # 4 s after the last line
                    (111.5, {"key": "a/s/2", "status": "failed"}),
                    (112.0, {"key": "a/s/3", "status": "ok", "success": False})):  # the last: always
        clock.now = at
        progress.finished(row)
    progress.close()
    assert stream.getvalue().splitlines() == [
        "[1/4] failed 0  last a/s/0: ok  ETA 0m03s",  # 1 trial a second, 3 to go
        "[3/4] failed 1  last a/s/2: failed  ETA 0m03s",  # 3 in 11.5 s: 1 to go at 3.83 s each
        "[4/4] failed 1  last a/s/3: no  ETA 0m00s"]
    assert (progress.done, progress.failed) == (4, 1)


def test_on_a_terminal_the_line_is_rewritten_in_place(clock):
    class Terminal(io.StringIO):
        def isatty(self):
            return True
    stream = Terminal()
    progress = BenchProgress(2, stream)
    clock.now = 100.5
    progress.finished({"key": "a/s/0", "status": "ok", "success": True})
    clock.now = 101.0
    progress.finished({"key": "a/s/1", "status": "ok", "success": True})
    progress.close()
    first = "\r" + "[1/2] failed 0  last a/s/0: ok  ETA 0m00s".ljust(100)
    second = "\r" + "[2/2] failed 0  last a/s/1: ok  ETA 0m00s".ljust(100)
    assert stream.getvalue() == first + second + "\n"
    quiet = Terminal()
    BenchProgress(2, quiet).close()  # nothing was written: no newline either
    assert quiet.getvalue() == ""


@pytest.mark.parametrize("seconds, text", [(0, "0m00s"), (59.9, "0m59s"), (61, "1m01s"),
                                           (3599, "59m59s"), (3600, "1h00m"), (3661, "1h01m"), (36000, "10h00m")])
def test_durations(seconds, text):
    assert _duration(seconds) == text


def test_the_header_line_counts_what_is_in_the_file_and_what_runs(host, tmp_path, monkeypatch, capsys):
    suite = write_suite(tmp_path)
    bench(host, suite, FakeEngine(), monkeypatch, capsys)
    out = tmp_path / "out" / "small.jsonl"
    engine = FakeEngine()
    monkeypatch.setattr(command, "run_local", engine)
    args = argparse.Namespace(suite=str(suite), results=None, jobs=3, engine="local", address=None, out=out,
                              retry_failed=False, only=["builtin"])
    assert command.cmd_bench(args, host) == ExitCode.OK
    err = capsys.readouterr().err
    assert err.splitlines()[0] == f"uvs bench: small: 3 trials, 3 already in {out}, 0 to run on local (3 jobs)"
    assert engine.ran == []
    assert all(r["baseline"] == "builtin" and r["provenance"]["suite_file"] == str(suite) for r in read_results(out))


def test_a_killed_runs_markers_are_cleared_before_the_trials(host, tmp_path, monkeypatch, capsys):
    suite = write_suite(tmp_path, trials=1)
    marker = tmp_path / "out" / "small-runs" / ".running" / "builtin-here-0"
    marker.parent.mkdir(parents=True)
    marker.write_text("")
    bench(host, suite, FakeEngine(), monkeypatch, capsys)
    assert not marker.parent.exists()


@pytest.mark.parametrize("raised, status", [(KeyboardInterrupt(), ExitCode.INTERRUPTED),
                                            (KeyboardInterrupt(command.TERMINATED), ExitCode.TERMINATED)])
def test_an_interrupt_keeps_the_finished_rows_and_says_how_many(host, tmp_path, monkeypatch, capsys, raised, status):
    suite = write_suite(tmp_path)

    def interrupted(trials, jobs, on_row):
        assert signal.getsignal(signal.SIGTERM) is command._interrupt  # `kill` stops the suite like Ctrl-C
        FakeEngine()(trials[:2], jobs, on_row)
        raise raised
    code, _, err = bench(host, suite, interrupted, monkeypatch, capsys)
    out = tmp_path / "out" / "small.jsonl"
    assert code == status and len(read_results(out)) == 2
    assert err.splitlines()[-1] == (
        f"uvs bench: interrupted; 2 finished trials are in {out} (rerun to continue)")


def test_sigterm_becomes_the_terminated_interrupt():
    with pytest.raises(KeyboardInterrupt) as caught:
        command._interrupt(signal.SIGTERM, None)
    assert str(caught.value) == command.TERMINATED == "SIGTERM"


def test_the_ray_engine_gets_the_address_and_its_start_up_is_said(host, tmp_path, monkeypatch, capsys):
    suite = write_suite(tmp_path, trials=1)
    called = {}

    def ray(trials, jobs, on_row, address):
        called.update(jobs=jobs, address=address)
        FakeEngine()(trials, jobs, on_row)
        return {"startup_s": 2.25}
    monkeypatch.setattr(command, "run_ray", ray)
    code, _, err = bench(host, suite, FakeEngine(), monkeypatch, capsys, engine="ray", address="ray://head:10001",
                         jobs=4)
    assert code == ExitCode.OK and called == {"jobs": 4, "address": "ray://head:10001"}
    assert "to run on ray (4 jobs)" in err and "uvs bench: Ray start-up 2.2 s" in err.splitlines()


def test_the_report_leaves_out_rows_of_another_spec_still_in_the_file(host, tmp_path, monkeypatch, capsys):
    suite = write_suite(tmp_path, trials=2)
    bench(host, suite, FakeEngine(), monkeypatch, capsys)
    write_suite(tmp_path, pipeline_extra="# an edit\n", trials=2)
    _, out, _ = bench(host, suite, FakeEngine(), monkeypatch, capsys)
    assert len(read_results(tmp_path / "out" / "small.jsonl")) == 8  # the old rows stay in the file
    assert "| builtin | 2 |" in out and "| third | 2 |" in out and "versions of the code" not in out


def test_only_names_unknown_variants_and_selects_known_ones(host, tmp_path, monkeypatch, capsys):
    suite = write_suite(tmp_path, trials=2)
    engine = FakeEngine()
    bench(host, suite, engine, monkeypatch, capsys, only=["third"])
    assert engine.ran == ["third/here/0", "third/here/1"]
    engine = FakeEngine()
    bench(host, suite, engine, monkeypatch, capsys, only=["here"])  # a scenario: every variant of it
    assert sorted(engine.ran) == ["builtin/here/0", "builtin/here/1"]  # third's rows are in the file already
    with pytest.raises(UvsError) as caught:
        bench(host, suite, FakeEngine(), monkeypatch, capsys, only=["nope", "third", "also"])
    assert str(caught.value) == ("--only also, nope: not a variant or scenario of suite 'small'; "
                                 "variants: builtin, third; scenarios: here")


def test_the_command_line_mistakes_and_the_report_subcommand(host, tmp_path, monkeypatch, capsys):
    suite = write_suite(tmp_path, trials=1)
    with pytest.raises(UvsError, match="^--jobs must be at least 1, got 0$"):
        bench(host, suite, FakeEngine(), monkeypatch, capsys, jobs=0)
    with pytest.raises(UvsError, match=r"^uvs bench: unexpected argument x.jsonl; did you mean `uvs bench report "
                                       r"x.jsonl`\?$"):
        bench(host, suite, FakeEngine(), monkeypatch, capsys, results="x.jsonl")
    with pytest.raises(UvsError, match="^uvs bench report: give the results file"):
        bench(host, "report", FakeEngine(), monkeypatch, capsys)
    bench(host, suite, FakeEngine(), monkeypatch, capsys)
    code, out, _ = bench(host, "report", FakeEngine(), monkeypatch, capsys, results=tmp_path / "out" / "small.jsonl")
    assert code == ExitCode.OK and "| builtin | 1 |" in out
