"""`uvs bench` from real command lines (the parser of `uvs`, the local engine replaced): where the
results go without --out, the defaults of --jobs and --engine, options as typed, --only
repeated, the header counts of a partial rerun, the report of this run's trials only; the
progress line's timing."""

from __future__ import annotations

import io
import os
from pathlib import Path

import pytest
from bench_fakes import FakeEngine, write_suite

from uvs_core.bench import command
from uvs_core.bench.command import BenchProgress
from uvs_core.bench.results import read_results
from uvs_core.cli import build_parser
from uvs_core.errors import ExitCode, UvsError
from uvs_core.testing import kinematic_world

pytestmark = pytest.mark.usefixtures("no_figures", "keep_sigterm")


class RecordingEngine(FakeEngine):
    """FakeEngine that also keeps the jobs it was given and where the trials keep their runs."""

    def __call__(self, trials, jobs, on_row):
        self.jobs, self.runs_dirs = jobs, {trial.runs_dir for trial in trials}
        super().__call__(trials, jobs, on_row)


def uvs_bench(host, argv: list[str], engine, monkeypatch, capsys) -> tuple[int, str, str]:
    """`uvs bench ARGV...` as the command line parses it: (status, stdout, stderr)."""
    monkeypatch.setattr(command, "run_local", engine)
    args = build_parser(host).parse_args(["bench", *argv])
    status = args.handler(args, host)
    captured = capsys.readouterr()
    return status, captured.out, captured.err


@pytest.mark.parametrize("cores, jobs", [(6, 6), (None, 1)])
def test_a_bare_command_line_writes_bench_out_with_a_job_per_core_locally(host, tmp_path, monkeypatch, capsys,
                                                                         cores, jobs):
    """`uvs bench SUITE.yaml`: bench-out/<suite name>.jsonl, its runs in bench-out/<name>-runs,
    the local engine with a job per core (one where the core count is unknown)."""
    write_suite(tmp_path)
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(os, "cpu_count", lambda: cores)
    engine = RecordingEngine()
    status, _, err = uvs_bench(host, ["suite.yaml"], engine, monkeypatch, capsys)
    assert status == ExitCode.OK and len(read_results(tmp_path / "bench-out" / "small.jsonl")) == 6
    assert err.splitlines()[0] == ("uvs bench: small: 6 trials, 0 already in bench-out/small.jsonl, "
                                   f"6 to run on local ({jobs} jobs)")
    assert engine.jobs == jobs and engine.runs_dirs == {str(Path("bench-out") / "small-runs")}


def test_options_as_typed_and_a_rerun_counts_what_is_already_there(host, tmp_path, monkeypatch, capsys):
    """--jobs N, --out PATH and --only given twice; the rerun's header line counts the trials
    already in the file apart from those it runs."""
    suite = write_suite(tmp_path)
    out = tmp_path / "elsewhere" / "r.jsonl"
    first = RecordingEngine()
    uvs_bench(host, [str(suite), "--jobs", "3", "--out", str(out), "--only", "builtin"], first, monkeypatch, capsys)
    assert first.jobs == 3 and sorted(first.ran) == ["builtin/here/0", "builtin/here/1", "builtin/here/2"]
    assert first.runs_dirs == {str(tmp_path / "elsewhere" / "r-runs")}
    rerun = RecordingEngine()
    status, _, err = uvs_bench(host, [str(suite), "--out", str(out), "--jobs", "2", "--only", "builtin",
                                      "--only", "third"], rerun, monkeypatch, capsys)
    assert status == ExitCode.OK and sorted(rerun.ran) == ["third/here/0", "third/here/1", "third/here/2"]
    assert err.splitlines()[0] == f"uvs bench: small: 6 trials, 3 already in {out}, 3 to run on local (2 jobs)"
    assert len(read_results(out)) == 6


def test_the_report_leaves_out_seeds_the_suite_no_longer_has(host, tmp_path, monkeypatch, capsys):
    """After trials: 3 -> 2, seeds 0 and 1 are not run again and the report counts them alone,
    though seed 2's rows stay in the results file."""
    suite = write_suite(tmp_path, trials=3)
    out = tmp_path / "r.jsonl"
    uvs_bench(host, [str(suite), "--out", str(out)], FakeEngine(), monkeypatch, capsys)
    write_suite(tmp_path, trials=2)
    again = FakeEngine()
    status, text, _ = uvs_bench(host, [str(suite), "--out", str(out)], again, monkeypatch, capsys)
    assert status == ExitCode.OK and again.ran == [] and len(read_results(out)) == 6
    assert "| builtin | 2 |" in text and "| third | 2 |" in text and "| builtin | 3 |" not in text


def test_an_unknown_only_lists_every_variant_and_scenario(host, tmp_path, monkeypatch, capsys):
    (tmp_path / "pipeline.yaml").write_text(kinematic_world.pipeline_text(tmp_path / "runs", mode="lockstep"))
    suite = tmp_path / "suite.yaml"
    suite.write_text("name: two\npipeline: pipeline.yaml\ntrials: 1\nvariants:\n  - name: a\n  - name: b\n"
                     "scenarios:\n  - name: here\n  - name: there\n")
    with pytest.raises(UvsError) as caught:
        uvs_bench(host, [str(suite), "--out", str(tmp_path / "r.jsonl"), "--only", "nope"], FakeEngine(),
                  monkeypatch, capsys)
    assert str(caught.value) == ("--only nope: not a variant or scenario of suite 'two'; variants: a, b; "
                                 "scenarios: here, there")


def test_a_stray_results_argument_is_named_as_the_path_to_report(host, tmp_path, monkeypatch, capsys):
    """`uvs bench SUITE ./r.jsonl`: the hint names the path as `uvs bench report` takes it."""
    suite = write_suite(tmp_path, trials=1)
    with pytest.raises(UvsError) as caught:
        uvs_bench(host, [str(suite), "./r.jsonl"], FakeEngine(), monkeypatch, capsys)
    assert str(caught.value) == "uvs bench: unexpected argument r.jsonl; did you mean `uvs bench report r.jsonl`?"


def test_the_first_line_comes_at_once_and_then_not_within_ten_seconds(clock):
    """However soon after the clock's zero the first trial finishes (here 0.75 s: perf_counter
    may start near 0), its line is written; a trial exactly 10 s after that line gets none."""
    stream = io.StringIO()
    clock.now = 0.25
    progress = BenchProgress(3, stream)
    clock.now = 0.75
    progress.finished({"key": "a/s/0", "status": "ok", "success": True})
    clock.now = 10.75
    progress.finished({"key": "a/s/1", "status": "ok", "success": True})
    assert stream.getvalue().splitlines() == ["[1/3] failed 0  last a/s/0: ok  ETA 0m01s"]
