"""Where a results file's rows came from (uvs_core/bench/provenance.py): the commit of a real git
checkout made here, clean, dirty or absent; the machine; the seeds as ranges; the report's lines
for rows of one run, of several, and of none."""

from __future__ import annotations

import datetime
import os
import platform
import subprocess

import pytest

from uvs_core.bench import provenance
from uvs_core.bench.provenance import describe, git_commit, seed_ranges


def git(where, *args):
    subprocess.run(["git", *args], cwd=where, check=True, capture_output=True,
                   env={**os.environ, "GIT_AUTHOR_NAME": "t", "GIT_AUTHOR_EMAIL": "t@t", "GIT_COMMITTER_NAME": "t",
                        "GIT_COMMITTER_EMAIL": "t@t"})


@pytest.fixture
def checkout(tmp_path):
    git(tmp_path, "init", "-q")
    (tmp_path / "tracked.txt").write_text("one\n")
    git(tmp_path, "add", "tracked.txt")
    git(tmp_path, "commit", "-q", "-m", "first")
    head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=tmp_path, capture_output=True, text=True).stdout.strip()
    return tmp_path, head


def test_the_commit_of_a_clean_checkout_and_untracked_files_do_not_dirty_it(checkout):
    where, head = checkout
    assert git_commit(where) == head[:12] and len(head) == 40
    (where / "new.txt").write_text("untracked\n")
    assert git_commit(where) == head[:12]


def test_a_changed_tracked_file_marks_the_commit_dirty(checkout):
    where, head = checkout
    (where / "tracked.txt").write_text("two\n")
    assert git_commit(where) == head[:12] + "+dirty"


def test_outside_a_checkout_or_without_git_the_commit_is_unknown(tmp_path, monkeypatch):
    assert git_commit(tmp_path) == "unknown" == provenance.UNKNOWN
    monkeypatch.setenv("PATH", str(tmp_path))  # no git to run
    assert git_commit(tmp_path) == "unknown"


def test_the_commit_by_default_is_that_of_the_uvs_core_it_runs_from(monkeypatch):
    import uvs_core
    seen = []
    real = subprocess.run

    def run(args, cwd=None, **kwargs):
        seen.append(cwd)
        return real(args, cwd=cwd, **kwargs)
    monkeypatch.setattr(provenance.subprocess, "run", run)
    git_commit()
    assert seen and seen[0] == provenance.Path(uvs_core.__file__).parent


def test_machine_and_time():
    assert provenance.machine() == f"{platform.platform()}, {os.cpu_count()} CPUs"
    started = datetime.datetime.fromisoformat(provenance.now())
    assert started.tzinfo is not None and started.utcoffset() == datetime.timedelta(0)
    assert abs((datetime.datetime.now(datetime.timezone.utc) - started).total_seconds()) < 5
    assert started.microsecond == 0


def test_a_suite_runs_provenance(tmp_path, monkeypatch):
    suite = tmp_path / "s.yaml"
    suite.write_bytes(b"name: s\n")
    monkeypatch.setattr(provenance, "git_commit", lambda: "abc")
    run = provenance.suite_run(suite)
    assert run["suite_file"] == str(suite) and run["commit"] == "abc" and run["machine"] == provenance.machine()
    import hashlib
    assert run["suite_digest"] == hashlib.sha256(b"name: s\n").hexdigest()[:12]


@pytest.mark.parametrize("seeds, text", [([], ""), ([4], "4"), ([3, 1, 2, 0, 7, 7], "0-3, 7"),
                                         ([0, 2, 4], "0, 2, 4"), ([5, 6, 9, 10, 11], "5-6, 9-11")])
def test_seed_ranges(seeds, text):
    assert seed_ranges(seeds) == text


def test_the_reports_lines_name_each_distinct_value_and_unknown_for_rows_without_one():
    one = {"suite_file": "a.yaml", "suite_digest": "d1", "started": "t1", "commit": "c1", "machine": "m1"}
    other = {"suite_file": "a.yaml", "suite_digest": "d2", "started": "t2", "commit": "c1", "machine": "m1"}
    rows = [{"scenario": "wide", "seed": 0, "provenance": one}, {"scenario": "wide", "seed": 1, "provenance": one},
            {"scenario": "paper", "seed": 0, "provenance": other}]
    assert describe(rows) == [("suite", "a.yaml (sha256 d1); a.yaml (sha256 d2)"), ("trials run", "t1; t2"),
                              ("commit", "c1"), ("machine", "m1"), ("seeds", "wide: 0-1; paper: 0")]
    bare = [{"scenario": "s", "seed": 2}, {"scenario": "s", "seed": 3, "provenance": {"suite_file": "b.yaml"}}]
    assert describe(bare) == [("suite", "unknown; b.yaml (sha256 unknown)"), ("trials run", "unknown"),
                              ("commit", "unknown"), ("machine", "unknown"), ("seeds", "s: 2-3")]
