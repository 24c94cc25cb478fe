"""Where a suite's rows came from: the suite file and its digest, when the suite ran, the commit
of the uvs checkout that ran it and the machine. `uvs bench` stores it in every row it appends
(rows of several runs can share a results file), and the report prints what its rows carry."""

from __future__ import annotations

import datetime
import hashlib
import os
import platform
import subprocess
from pathlib import Path

UNKNOWN = "unknown"


def file_digest(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()[:12]


def git_commit(where: Path | None = None) -> str:
    """The commit checked out where uvs_core lives (a `+dirty` suffix with uncommitted changes
    to tracked files), or "unknown" outside a git checkout (an installed wheel) or without git."""
    if where is None:
        import uvs_core
        where = Path(uvs_core.__file__).parent
    try:
        commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=where, capture_output=True, text=True,
                                timeout=10)
        if commit.returncode != 0:
            return UNKNOWN
        # bytes: a file name need not be UTF-8, and only whether anything is listed matters
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=where,
                               capture_output=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return UNKNOWN
    return commit.stdout.strip()[:12] + ("+dirty" if dirty.stdout.strip() else "")


def machine() -> str:
    return f"{platform.platform()}, {os.cpu_count() or '?'} CPUs"


def now() -> str:
    return datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")


def suite_run(suite_path: Path) -> dict:
    """The provenance of one `uvs bench SUITE.yaml` run (the suite path as given, not resolved:
    no machine's absolute paths in a results file that may be shared)."""
    return {"suite_file": str(suite_path), "suite_digest": file_digest(suite_path), "started": now(),
            "commit": git_commit(), "machine": machine()}


def seed_ranges(seeds) -> str:
    """0, 1, 2, 3, 7 -> "0-3, 7"."""
    ordered, parts = sorted(set(seeds)), []
    for seed in ordered:
        if parts and seed == parts[-1][1] + 1:
            parts[-1][1] = seed
        else:
            parts.append([seed, seed])
    return ", ".join(f"{a}" if a == b else f"{a}-{b}" for a, b in parts)


def describe(rows: list[dict]) -> list[tuple[str, str]]:
    """(what, value) lines for a report of `rows`: each distinct value the rows carry (a
    results file from several runs has several; "unknown" for rows stored without provenance)
    and the seeds per scenario. Nothing of the moment the report is made: the same rows give the
    same report."""
    runs = [row.get("provenance") or {} for row in rows]

    def distinct(value) -> str:
        return "; ".join(dict.fromkeys(value(run) for run in runs)) or UNKNOWN

    seeds: dict[str, list[int]] = {}
    for row in rows:
        seeds.setdefault(row["scenario"], []).append(row["seed"])
    return [("suite", distinct(_suite)),
            ("trials run", distinct(lambda run: str(run.get("started", UNKNOWN)))),
            ("commit", distinct(lambda run: str(run.get("commit", UNKNOWN)))),
            ("machine", distinct(lambda run: str(run.get("machine", UNKNOWN)))),
            ("seeds", "; ".join(f"{scenario}: {seed_ranges(values)}" for scenario, values in seeds.items()))]


def _suite(run: dict) -> str:
    if "suite_file" not in run:
        return UNKNOWN
    return f"{run['suite_file']} (sha256 {run.get('suite_digest', UNKNOWN)})"
