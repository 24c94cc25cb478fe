"""benchmarks/results_file.py's provenance: the commit, and whether uvs_core/ or plugins/ had
changes on top of it (a results file that says "clean" must have run committed code)."""

from __future__ import annotations

import shutil
import subprocess

from checkout import ROOT, load_script


def _git(where, *args):
    subprocess.run(["git", "-c", "user.name=t", "-c", "user.email=t@t", *args], cwd=where, check=True,
                   capture_output=True)


def _results_file_in(repo):
    """results_file.py as it sits in a checkout `repo` (its folder benchmarks/, code in uvs_core/)."""
    (repo / "benchmarks").mkdir(parents=True)
    shutil.copy(ROOT / "benchmarks" / "results_file.py", repo / "benchmarks" / "results_file.py")
    (repo / "uvs_core").mkdir()
    (repo / "uvs_core" / "step.py").write_text("x = 1\n")
    (repo / "docs").mkdir()
    (repo / "docs" / "page.md").write_text("# page\n")
    _git(repo, "init", "-q")
    _git(repo, "add", ".")
    _git(repo, "commit", "-q", "-m", "start")
    return load_script(repo / "benchmarks" / "results_file.py")


def test_a_change_to_the_code_marks_the_results_dirty_and_one_to_the_docs_does_not(tmp_path):
    results_file = _results_file_in(tmp_path)
    clean = results_file.provenance()
    assert clean["dirty"] is False and len(clean["commit"]) >= 7
    (tmp_path / "docs" / "page.md").write_text("# page, edited\n")
    assert results_file.provenance()["dirty"] is False
    (tmp_path / "uvs_core" / "step.py").write_text("x = 2\n")
    assert results_file.provenance() == {"commit": clean["commit"], "dirty": True}
