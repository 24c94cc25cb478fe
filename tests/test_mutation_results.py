"""The committed mutation scores (benchmarks/results/mutation.json, written by
scripts/mutation_summary.py --write) still describe the code, without rerunning mutmut: every
module of [tool.mutmut] only_mutate has a row, scored over all its mutants, whose source digest is
the module's source today (a module changed since its run has a stale score), and each row names
every mutant it counts as not killed (the tests still to write, docs/testing.md)."""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path

import tomllib

ROOT = Path(__file__).resolve().parent.parent
RESULTS = json.loads((ROOT / "benchmarks/results/mutation.json").read_text())["results"]
ROWS = {row["module"]: row for row in RESULTS["modules"]}
ONLY_MUTATE = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["mutmut"]["only_mutate"]


def module_name(path: str) -> str:
    return path.removesuffix(".py").replace("/", ".")


def summary_script():
    """scripts/mutation_summary.py, which wrote the digests: the same module-to-file mapping."""
    spec = importlib.util.spec_from_file_location("mutation_summary", ROOT / "scripts" / "mutation_summary.py")
    module = importlib.util.module_from_spec(spec)  # type: ignore[arg-type]
    sys.modules.setdefault("mutation_summary", module)  # its dataclasses look their module up there
    spec.loader.exec_module(module)  # type: ignore[union-attr]
    return module


def rerun(module: str) -> str:
    return (f"rerun: bash scripts/mutation.sh '{module}.*' && .venv/bin/python scripts/mutation_summary.py "
            f"--write '{module}.*'")


def test_every_mutated_module_has_a_complete_score():
    for path in ONLY_MUTATE:
        module = module_name(path)
        assert module in ROWS, f"{module} is in only_mutate but has no mutation score; {rerun(module)}"
        row = ROWS[module]
        assert row["checked"] == row["mutants"], (f"{module}: {row['checked']} of {row['mutants']} mutants checked; "
                                                  f"{rerun(module)}")


def test_no_module_has_changed_since_its_mutation_run():
    digest = summary_script().source_digest
    stale = [module for module in ROWS if digest(module) != RESULTS["source_sha256"][module]]
    assert not stale, f"changed since their mutation run (scores stale): {stale}; {rerun(stale[0])}"


def test_each_row_names_the_mutants_it_counts_as_not_killed():
    for module, row in ROWS.items():
        not_killed = RESULTS["not_killed"][module]
        assert len(not_killed) == row["survived"] + row["other"], module
        assert row["killed"] + row["equivalent"] + len(not_killed) == row["checked"], module
