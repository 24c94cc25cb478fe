"""The commit and machine in a suite's provenance when git is slow, when a changed file's name is
not UTF-8, and when the machine does not tell its CPU count."""

from __future__ import annotations

import os
import subprocess

import pytest
from test_provenance import checkout, git  # noqa: F401 (checkout: a fixture)

from uvs_core.bench import provenance


class SlowGit:
    """subprocess.run for git that answers after `delay` s of `slow` (rev-parse or status), as
    subprocess.run would: TimeoutExpired when the caller waits less."""

    def __init__(self, slow: str, delay: float):
        self.slow, self.delay = slow, delay

    def __call__(self, args, cwd=None, timeout=None, **kwargs):
        if args[1] == self.slow and timeout is not None and timeout < self.delay:
            raise subprocess.TimeoutExpired(args, timeout)
        stdout = "0123456789abcdef0123456789abcdef01234567\n" if args[1] == "rev-parse" else b""
        return subprocess.CompletedProcess(args, 0, stdout=stdout, stderr="")


@pytest.mark.parametrize("slow", ["rev-parse", "status"])
def test_git_gets_ten_seconds_to_answer(monkeypatch, tmp_path, slow):
    """A git that hangs (a lock, a network file system) leaves the commit "unknown" after 10 s
    rather than holding up `uvs bench`."""
    monkeypatch.setattr(provenance.subprocess, "run", SlowGit(slow, 9.5))
    assert provenance.git_commit(tmp_path) == "0123456789ab"
    monkeypatch.setattr(provenance.subprocess, "run", SlowGit(slow, 10.5))
    assert provenance.git_commit(tmp_path) == "unknown"


def test_a_machine_without_a_cpu_count(monkeypatch):
    monkeypatch.setattr(provenance.os, "cpu_count", lambda: None)
    assert provenance.machine().endswith(", ? CPUs")


def test_a_changed_file_whose_name_is_not_utf8_marks_the_commit_dirty(checkout):  # noqa: F811
    """git lists such a name as raw bytes (core.quotepath=false): still just "changes"."""
    where, _ = checkout
    git(where, "config", "core.quotepath", "false")
    name = os.fsdecode(b"caf\xe9.txt")  # Latin-1, not UTF-8
    (where / name).write_text("one\n")
    git(where, "add", "-A")
    git(where, "commit", "-q", "-m", "a Latin-1 name")
    commit = provenance.git_commit(where)
    assert not commit.endswith("+dirty")
    (where / name).write_text("two\n")
    assert provenance.git_commit(where) == commit + "+dirty"
