"""`uvs bench` without a simulator: the kinematic world's pipelines and an engine that makes the
rows at once, to pin what the command decides from its results file: which trials it runs again
(a stale spec, a code change), its exit status (the same on a rerun that runs nothing), the
code-version note and the provenance every row and the report carry."""

from __future__ import annotations

import csv
import hashlib
import subprocess
from pathlib import Path

import pytest
from bench_fakes import FakeEngine, ThirdPartyDots, bench, write_suite

from uvs_core.bench.report import _mixed_code_note
from uvs_core.bench.results import read_results
from uvs_core.bench.trials import code_digest, trial_spec
from uvs_core.errors import ExitCode
from uvs_core.testing import kinematic_world

pytestmark = pytest.mark.usefixtures("no_figures", "keep_sigterm")


def test_exit_status_comes_from_the_results_the_same_on_a_rerun(host, tmp_path, monkeypatch, capsys):
    suite = write_suite(tmp_path)
    first = FakeEngine(crash={1})
    status, out, _ = bench(host, suite, first, monkeypatch, capsys)
    assert status == ExitCode.NOT_CONVERGED and len(first.ran) == 6
    assert "versions of the code" not in out  # the third-party variant's digest differs: no mix
    again = FakeEngine()
    status, out, _ = bench(host, suite, again, monkeypatch, capsys)
    assert again.ran == [] and status == ExitCode.NOT_CONVERGED and "versions of the code" not in out
    retried = FakeEngine()
    status, _, _ = bench(host, suite, retried, monkeypatch, capsys, retry_failed=True)
    assert sorted(retried.ran) == ["builtin/here/1", "third/here/1"] and status == ExitCode.OK
    status, _, _ = bench(host, suite, FakeEngine(), monkeypatch, capsys)
    assert status == ExitCode.OK


def test_a_changed_pipeline_makes_every_stored_row_stale(host, tmp_path, monkeypatch, capsys):
    suite = write_suite(tmp_path, trials=2)
    bench(host, suite, FakeEngine(), monkeypatch, capsys)
    write_suite(tmp_path, pipeline_extra="# an edit\n", trials=2)
    rerun = FakeEngine()
    bench(host, suite, rerun, monkeypatch, capsys)
    assert sorted(rerun.ran) == ["builtin/here/0", "builtin/here/1", "third/here/0", "third/here/1"]
    rows = read_results(tmp_path / "out" / "small.jsonl")
    assert len(rows) == 8 and len({r["spec"] for r in rows}) == 8


def test_rows_and_report_carry_provenance_and_rounded_numbers(host, tmp_path, monkeypatch, capsys):
    suite = write_suite(tmp_path)
    _, out, _ = bench(host, suite, FakeEngine(), monkeypatch, capsys)
    rows = read_results(tmp_path / "out" / "small.jsonl")
    digest = hashlib.sha256(suite.read_bytes()).hexdigest()[:12]
    commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=Path(__file__).parent, capture_output=True,
                            text=True).stdout.strip()[:12]
    provenance = rows[0]["provenance"]
    assert provenance["suite_file"] == str(suite) and provenance["suite_digest"] == digest
    assert provenance["commit"].startswith(commit or "unknown")
    assert "CPUs" in provenance["machine"] and provenance["started"][:2] == "20"
    report = tmp_path / "out" / "small-report"
    text = (report / "report.md").read_text()
    for expected in (f"- suite: {suite} (sha256 {digest})", f"- commit: {provenance['commit']}",
                     f"- machine: {provenance['machine']}", f"- trials run: {provenance['started']}",
                     "- seeds: here: 0-2"):
        assert expected in text and expected in out
    # compute 0.123456 ms: 3 significant digits in the markdown, 4 in the CSV
    assert "| 0.123 |" in text and "0.123456" not in text
    lines = (report / "report.csv").read_text().splitlines()
    assert lines[0].startswith("# results: ") and f"# suite: {suite} (sha256 {digest})" in lines
    table = list(csv.DictReader(line for line in lines if not line.startswith("#")))
    assert [r["compute_ms_median"] for r in table] == ["0.1235", "0.1235"]
    assert [r["time_median_s"] for r in table] == ["2.0", "2.0"]


def test_the_code_note_names_only_a_variant_whose_rows_differ_in_code():
    def r(variant, seed, code, scenario="s"):
        return {"key": f"{variant}/{scenario}/{seed}", "variant": variant, "scenario": scenario, "code": code}
    assert _mixed_code_note([r("a", 0, "c1"), r("a", 1, "c1"), r("b", 0, "c2"), r("b", 1, "c2")]) == ""
    note = _mixed_code_note([r("a", 0, "c1"), r("a", 1, "c3"), r("b", 0, "c2")])
    assert note.startswith("note: rows of the same variant come from 2 versions of the code (a in s: c1, c3)")
    assert "b in" not in note


def test_the_spec_digest_takes_in_the_code_and_every_input():
    spec = trial_spec("text", ["a=1"], {"roll_deg": 10}, 3, "code1")
    assert spec == trial_spec("text", ["a=1"], {"roll_deg": 10}, 3, "code1")
    inputs = ("text", ["a=1"], {"roll_deg": 10}, 3, "code1")
    changed = [trial_spec(*inputs[:i], other, *inputs[i + 1:])
               for i, other in enumerate(("text2", ["a=2"], {"roll_deg": 11}, 4, "code2"))]
    assert spec not in changed and len(set(changed)) == 5


def test_the_code_digest_changes_with_run_time_code_not_with_the_report(tmp_path, monkeypatch):
    import uvs_core
    core = tmp_path / "uvs_core"
    for name in ("__init__.py", "runtime/servo_run.py", "bench/report.py", "replay.py"):
        (core / name).parent.mkdir(parents=True, exist_ok=True)
        (core / name).write_text(f"# {name}\n")
    monkeypatch.setattr(uvs_core, "__file__", str(core / "__init__.py"))
    digest = code_digest([ThirdPartyDots])
    (core / "bench" / "report.py").write_text("# another report\n")
    (core / "replay.py").write_text("# another replay\n")
    assert code_digest([ThirdPartyDots]) == digest
    (core / "runtime" / "servo_run.py").write_text("# another servo run\n")
    changed = code_digest([ThirdPartyDots])
    assert changed != digest
    # the plugin's own file (bench_fakes.py) is in it too: the built-in fake_dots has another digest
    assert code_digest([kinematic_world.FakeDots]) != changed
