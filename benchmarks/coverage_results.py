"""Publish the line coverage of a test run as benchmarks/results/coverage.json: the total, per
package, and every file below 90 % with what no test runs there (the reasons are kept from the
last published file; a file newly below 90 % gets "not yet explained" until someone writes it).

    bash scripts/test.sh                         # the suite under coverage
    .venv/bin/python -m coverage json -o coverage-report.json
    .venv/bin/python benchmarks/coverage_results.py coverage-report.json --note "..."
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path

from results_file import RESULTS_DIR, write_results

PACKAGES = ("uvs_core", "plugins")
BELOW = 90


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("report", type=Path, help="the output of `coverage json`")
    parser.add_argument("--note", help="how the run was made (which machine, how many tests, how long)")
    args = parser.parse_args()
    root = RESULTS_DIR.parent.parent
    report = json.loads(args.report.read_text())
    files = {os.path.relpath(name, root) if os.path.isabs(name) else name: data
             for name, data in report["files"].items()}
    published = RESULTS_DIR / "coverage.json"
    previous = json.loads(published.read_text())["results"].get("below_90_pct", []) if published.exists() else []
    reasons = {entry["file"]: entry["what no test runs"] for entry in previous}

    def summary(names) -> tuple[int, int]:
        return (sum(files[n]["summary"]["num_statements"] for n in names),
                sum(files[n]["summary"]["covered_lines"] for n in names))

    def pct(covered: int, statements: int) -> int:
        return round(100 * covered / statements) if statements else 100

    statements, covered = summary(files)
    by_package = []
    for package in PACKAGES:
        n, c = summary([name for name in files if name.startswith(package + "/")])
        by_package.append({"package": package, "statements": n, "covered_pct": pct(c, n)})
    below = []
    for name, data in files.items():
        n, c = data["summary"]["num_statements"], data["summary"]["covered_lines"]
        if n and pct(c, n) < BELOW:
            why = reasons.get(name, "not yet explained")
            below.append({"file": name, "covered_pct": pct(c, n), "what no test runs": why})
    below.sort(key=lambda entry: entry["covered_pct"])
    excluded = sum(data["summary"].get("excluded_lines", 0) for data in files.values())
    write_results("coverage", {"statements": statements, "covered_pct": pct(covered, statements),
                               "excluded_lines": excluded, "by_package": by_package, "below_90_pct": below},
                  note=args.note)


if __name__ == "__main__":
    main()
