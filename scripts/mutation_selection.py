"""Keep mutmut's results when the mutation test selection only grew.

mutmut resets every result when `pytest_add_cli_args_test_selection` (pyproject.toml) changes
at all: a full rerun, two hours here. Tests only added to it can kill more mutants but never
un-kill one, and mutmut already treats new tests that way (it reruns the survivors they cover).
So when the selection only gained test files since the last run (recorded in mutants/), this tells
mutmut its stored selection is the current one and the added tests are collected as new;
anything removed or reordered leaves mutmut to reset everything, as it would.

    .venv/bin/python scripts/mutation_selection.py   # run by scripts/mutation.sh before mutmut
"""

from __future__ import annotations

import json
from pathlib import Path

from mutmut.configuration import config

STATS = Path("mutants") / "mutmut-stats.json"
RECORDED = Path("mutants") / "uvs-test-selection.json"  # the selection of the last run


def main() -> None:
    selection = list(config().pytest_add_cli_args_test_selection)
    if STATS.exists() and RECORDED.exists():
        before = json.loads(RECORDED.read_text())
        stats = json.loads(STATS.read_text())
        if selection != before and _only_added(before, selection):
            stats["config_fingerprint"]["test_selection"] = config().config_fingerprint()["test_selection"]
            STATS.write_text(json.dumps(stats))
            added = [entry for entry in selection if entry not in before]
            print(f"mutation test selection grew by {', '.join(added)}: results kept, the new tests collected")
    if STATS.parent.exists():
        RECORDED.write_text(json.dumps(selection))


def _only_added(before: list[str], after: list[str]) -> bool:
    """Whether `after` is `before` with test files inserted (same order, nothing removed; an added
    option could deselect tests, so only test files count)."""
    remaining = iter(after)
    kept_in_order = all(any(entry == later for later in remaining) for entry in before)
    added = [entry for entry in after if entry not in before]
    return kept_in_order and all(entry.startswith("tests/") and entry.endswith(".py") for entry in added)


if __name__ == "__main__":
    main()
