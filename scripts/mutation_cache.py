"""Keep mutmut's cache (mutants/) right across edits of [tool.mutmut] in pyproject.toml.

A module added to `only_mutate` after a run already has its unmutated copy in mutants/ (every
source file is copied there), and mutmut takes that copy for an unchanged file and never mutates
it: the copy of each listed module without mutation data is removed, so mutmut generates its
mutants. Nor does mutmut know which tests call the new module's functions (it traced the tests
before they were mutated), so it would report its mutants as having no tests: every test's
coverage is collected again. That resets only survivors and no-test verdicts, never a kill.

The selection: mutmut resets every result when `pytest_add_cli_args_test_selection` (pyproject.toml) changes
at all: a full rerun, two hours here. Tests only added to it can kill more mutants but never
un-kill one, and mutmut already treats new tests that way (it reruns the survivors they cover).
So when the new selection collects every test the one of the last run (recorded in mutants/) did,
this tells mutmut its stored selection is the current one and the added tests are collected as
new; a selection that drops a test leaves mutmut to reset everything, as it would.

    .venv/bin/python scripts/mutation_cache.py   # run by scripts/mutation.sh before mutmut
"""

from __future__ import annotations

import hashlib
import json
import subprocess
import sys
from pathlib import Path

from mutmut.configuration import config

MUTANTS = Path("mutants")
STATS = MUTANTS / "mutmut-stats.json"
RECORDED = MUTANTS / "uvs-test-selection.json"  # the selection of the last run


def main() -> None:
    if forget_unmutated_copies():
        recollect_coverage()
    keep_results_if_the_selection_grew()


def forget_unmutated_copies() -> list[str]:
    """The newly listed modules whose unmutated copies were removed."""
    removed = []
    for path in config().only_mutate:  # as mutmut names them: uvs_plugins/ for plugins/
        copy, meta = MUTANTS / path, Path(f"{MUTANTS / path}.meta")
        if meta.exists() and not _readable(meta):  # a run killed while writing it: mutmut cannot load it
            meta.unlink()
            print(f"{path}: its mutation data in mutants/ was cut short; mutated again")
        if copy.exists() and not meta.exists():
            copy.unlink()
            removed.append(path)
            print(f"{path}: newly mutated, its unmutated copy in mutants/ removed")
    return removed


def _readable(meta: Path) -> bool:
    try:
        json.loads(meta.read_text())
    except ValueError:
        return False
    return True


def recollect_coverage() -> None:
    """Make mutmut take every test for new (its tests are those with a recorded duration), so it
    traces them all again and retests the survivors and no-test mutants of what they call."""
    if STATS.exists():
        stats = json.loads(STATS.read_text())
        stats["duration_by_test"] = {}
        STATS.write_text(json.dumps(stats))
        print("every test's coverage collected again: the new modules' functions were never traced")


def keep_results_if_the_selection_grew() -> None:
    selection = list(config().pytest_add_cli_args_test_selection)
    if STATS.exists() and RECORDED.exists():
        before = json.loads(RECORDED.read_text())
        stats = json.loads(STATS.read_text())
        stored = stats.get("config_fingerprint", {}).get("test_selection")
        # only when mutmut's results are those of the recorded selection (not of a run since
        # that changed it otherwise, or of a `mutmut run` outside this script)
        if selection != before and stored == _fingerprint(before) and _keeps_every_test(before, selection):
            stats["config_fingerprint"]["test_selection"] = config().config_fingerprint()["test_selection"]
            STATS.write_text(json.dumps(stats))
            print("mutation test selection changed and selects every test it did: results kept, the new tests "
                  "collected")
    if STATS.parent.exists():
        RECORDED.write_text(json.dumps(selection))


def _fingerprint(selection: list[str]) -> str:
    """mutmut's fingerprint of a test selection (Config.config_fingerprint's "test_selection")."""
    return hashlib.sha256(repr(tuple(selection)).encode()).hexdigest()[:12]


def _keeps_every_test(before: list[str], after: list[str]) -> bool:
    """Whether `after` selects every test `before` did, on today's test files (pytest collects
    both): a test file added, or an option that deselected tests dropped or narrowed."""
    old, new = _collected(before), _collected(after)
    return old is not None and new is not None and old <= new


def _collected(selection: list[str]) -> set[str] | None:
    """The test ids pytest collects with mutmut's selection arguments (None when it cannot)."""
    result = subprocess.run([sys.executable, "-m", "pytest", "--collect-only", "-q", "-p", "no:cacheprovider",
                             *selection], capture_output=True, text=True)
    if result.returncode not in (0, 5):  # 5: nothing collected
        return None
    return {line for line in result.stdout.splitlines() if "::" in line}


if __name__ == "__main__":
    main()
