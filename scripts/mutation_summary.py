"""Mutation score per module from mutmut's results (run by scripts/mutation.sh).

A mutant counts as killed when a test failed or timed out with it; the score is over the mutants
run so far (a run stopped early leaves some unchecked). Mutants listed in
scripts/mutation-equivalent.txt behave exactly like the original and are left out of the score;
every other survivor is printed, as a test still to write. Each entry there is the mutant's name
and why after '#', then, indented after '+ ', the line the mutant changes to: mutmut renumbers a
function's mutants when the function changes, so an entry whose mutant no longer makes that
change is refused (named, with what it makes now) instead of excusing another mutant.

    python scripts/mutation_summary.py ['uvs_core.runtime.safety.*' ...]
    python scripts/mutation_summary.py --write [PATTERNS]   # also to benchmarks/results/mutation.json

--write replaces the entries of the modules this run scored and keeps the others: each module's
row of scores, the mutants not killed, and the sha256 of its source when it was scored;
tests/test_mutation_results.py fails once a module has changed since (its score no longer
describes it) and names the command to rerun.
"""

from __future__ import annotations

import fnmatch
import hashlib
import json
import subprocess
import sys
from collections import defaultdict
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
EQUIVALENT_FILE = ROOT / "scripts" / "mutation-equivalent.txt"
KILLED = {"killed", "timeout", "segfault", "caught by type check"}  # a test run that crashed noticed the mutant too


@dataclass
class Equivalent:
    why: str
    mutated_line: str | None = None  # the line as the mutant changes it


def read_equivalent() -> dict[str, Equivalent]:
    """Mutant name -> why it is equivalent, and the line it changes to."""
    equivalent: dict[str, Equivalent] = {}
    name = None
    for line in EQUIVALENT_FILE.read_text(encoding="utf-8").splitlines():
        if line.startswith(" ") and line.strip().startswith("+ ") and name is not None:
            equivalent[name].mutated_line = line.strip()[2:].strip()
        elif line.strip() and not line.startswith("#"):
            name, _, why = line.partition("#")
            name = name.strip()
            equivalent[name] = Equivalent(why.strip())
    return equivalent


def mutated_lines(name: str) -> list[str]:
    """The lines mutant `name` changes to, stripped (its diff's '+' lines)."""
    from mutmut.mutation.diff_apply import get_diff_for_mutant
    diff = get_diff_for_mutant(name)
    return [line[1:].strip() for line in diff.splitlines() if line.startswith("+") and not line.startswith("+++")]


@contextmanager
def plugins_linked():
    """mutmut finds a mutant by its module's path: plugins/ seen as uvs_plugins/, as mutation.sh links it."""
    link = ROOT / "uvs_plugins"
    made = not link.exists()
    if made:
        link.symlink_to("plugins")
    try:
        yield
    finally:
        if made:
            link.unlink()


def stale_equivalents(equivalent: dict[str, Equivalent], results: dict[str, str], patterns: list[str]) -> list[str]:
    """The entries of the modules scored whose mutant no longer exists or no longer makes the
    change they were listed for, each with what it makes now."""
    stale = []
    for name, entry in equivalent.items():
        if patterns and not any(fnmatch.fnmatch(name, p) for p in patterns):
            continue
        if name not in results:
            stale.append(f"{name}: no such mutant now")
            continue
        now = mutated_lines(name)
        if entry.mutated_line is None or entry.mutated_line not in now:
            stale.append(f"{name}: listed for '+ {entry.mutated_line}', makes now: "
                         + " / ".join(f"'+ {line}'" for line in now))
    return stale


def read_results() -> dict[str, str]:
    """Mutant name -> mutmut's status, for every generated mutant."""
    out = subprocess.run([str(ROOT / ".venv/bin/mutmut"), "results", "--all", "true"], cwd=ROOT,
                         capture_output=True, text=True, check=True).stdout
    results = {}
    for line in out.splitlines():
        name, sep, status = line.strip().rpartition(": ")
        if sep and "__mutmut_" in name:
            results[name] = status
    return results


def module_of(name: str) -> str:
    parts = name.split(".")
    return ".".join(p for p in parts if not p.startswith(("x_", "xǁ")))


def source_of(module: str) -> Path:
    """The file a mutated module comes from (uvs_plugins is plugins/ in the repository)."""
    top, _, rest = module.partition(".")
    return ROOT / {"uvs_plugins": "plugins"}.get(top, top) / (rest.replace(".", "/") + ".py")


def source_digest(module: str) -> str:
    return hashlib.sha256(source_of(module).read_bytes()).hexdigest()


def main(patterns: list[str], write: bool = False, note: str | None = None) -> int:
    with plugins_linked():
        equivalent, results = read_equivalent(), read_results()
        if patterns:
            results = {k: v for k, v in results.items() if any(fnmatch.fnmatch(k, p) for p in patterns)}
        stale = stale_equivalents(equivalent, results, patterns)
    if stale:
        print(f"{EQUIVALENT_FILE.relative_to(ROOT)}: entries that no longer name the mutant they were listed "
              "for (a function changed and mutmut renumbered its mutants): check each and update it\n  "
              + "\n  ".join(stale), file=sys.stderr)
        return 1
    by_module: dict[str, list[tuple[str, str]]] = defaultdict(list)
    for name, status in sorted(results.items()):
        by_module[module_of(name)].append((name, status))
    print(f"{'module':34s} {'mutants':>7s} {'checked':>7s} {'killed':>6s} {'timeout':>7s} {'equiv':>5s} "
          f"{'survived':>8s} {'other':>5s} {'score':>6s}")
    open_survivors, table, wrongly_listed, listed_slow = [], [], [], []
    for module, rows in by_module.items():
        killed = sum(status in KILLED for _, status in rows)
        timeouts = sum(status == "timeout" for _, status in rows)  # counted in killed: the tests hung or crawled
        # a listed mutant that timed out is still equivalent (the machine was loaded); one a test
        # failed on counts as killed (and is named below: listed wrongly, or the test failed for another reason)
        listed_timeouts = sum(name in equivalent and status == "timeout" for name, status in rows)
        killed, timeouts = killed - listed_timeouts, timeouts - listed_timeouts
        equiv = listed_timeouts + sum(name in equivalent and status == "survived" for name, status in rows)
        wrongly_listed += [name for name, status in rows if name in equivalent and status in KILLED - {"timeout"}]
        listed_slow += [name for name, status in rows if name in equivalent and status == "timeout"]
        survived = [name for name, status in rows if status == "survived" and name not in equivalent]
        checked = sum(status != "not checked" for _, status in rows)
        other = checked - killed - equiv - len(survived)  # no tests, suspicious, segfault, ...
        scored = checked - equiv  # the score is over the mutants run so far, equivalent ones left out
        score = f"{100 * killed / scored:.1f}%" if scored else "-"
        print(f"{module:34s} {len(rows):7d} {checked:7d} {killed:6d} {timeouts:7d} {equiv:5d} {len(survived):8d} "
              f"{other:5d} {score:>6s}")
        not_killed = survived + [f"{name} ({status})" for name, status in rows
                                 if status not in KILLED | {"survived", "not checked"} and name not in equivalent]
        table.append({"module": module, "mutants": len(rows), "checked": checked, "killed": killed,
                      "killed_by_timeout": timeouts, "equivalent": equiv, "survived": len(survived),
                      "other": other, "score_pct": round(100 * killed / scored, 1) if scored else None,
                      "not_killed": not_killed})
        open_survivors += not_killed
    if listed_slow:
        print(f"\nListed in {EQUIVALENT_FILE.name} and timed out (counted as equivalent; rerun them alone to check):")
        print("\n".join(f"  {name}" for name in listed_slow))
    if wrongly_listed:
        print(f"\nListed in {EQUIVALENT_FILE.name}, but a test failed with them (a wrong listing, or a test that "
              "failed for another reason, such as the load): counted as killed")
        print("\n".join(f"  {name}" for name in wrongly_listed))
    if open_survivors:
        print("\nNot killed and not listed as equivalent (`.venv/bin/mutmut show NAME`):")
        print("\n".join(f"  {name}" for name in open_survivors))
    if write:
        write_merged(table, note)
    return 0


def write_merged(table: list[dict], note: str | None) -> None:
    """This run's modules, in place of the same modules' entries in benchmarks/results/mutation.json:
    the score table, and per module its mutants not killed, its source's sha256 and the commit."""
    sys.path.insert(0, str(ROOT / "benchmarks"))
    from results_file import RESULTS_DIR, git, write_results
    path = RESULTS_DIR / "mutation.json"
    kept = json.loads(path.read_text())["results"] if path.exists() else {}
    scored = {row["module"] for row in table}
    commit = git("rev-parse", "--short", "HEAD")

    def merged(key: str, new: dict) -> dict:
        old = kept.get(key) if isinstance(kept.get(key), dict) else {}
        return dict(sorted({**{m: v for m, v in old.items() if m not in scored}, **new}.items()))

    digests = merged("source_sha256", {row["module"]: source_digest(row["module"]) for row in table})
    rows = [row for row in kept.get("modules", []) if row["module"] not in scored and row["module"] in digests]
    rows = sorted(rows + [{k: v for k, v in row.items() if k != "not_killed"} for row in table],
                  key=lambda row: row["module"])
    write_results("mutation", {"score": "killed / (checked - equivalent); a mutant whose tests ran past the "
                                        "timeout counts as killed; 'other': no tests ran it, or mutmut could "
                                        "not tell",
                               "modules": rows,
                               "not_killed": merged("not_killed", {row["module"]: row["not_killed"] for row in table}),
                               "source_sha256": digests,
                               "scored_at_commit": merged("scored_at_commit", dict.fromkeys(scored, commit))},
                  note=note)


if __name__ == "__main__":
    import argparse
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("patterns", nargs="*", help="mutmut name patterns (default: every mutant)")
    parser.add_argument("--write", action="store_true", help="also write benchmarks/results/mutation.json")
    parser.add_argument("--note", help="with --write: how the run was made")
    args = parser.parse_args()
    if args.note and not args.write:
        parser.error("--note goes with --write")
    sys.exit(main(args.patterns, args.write, args.note))
