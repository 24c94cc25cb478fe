"""Keep a benchmark's numbers where a README number can be traced to: the report tables of a
`uvs bench` results file, with the date, the machine, the commit and the command that produced
them, as a small JSON file under benchmarks/results/ (committed with the README that quotes it).

    .venv/bin/python benchmarks/publish_results.py bench-out/camera_faults.jsonl \
        --command "uvs bench benchmarks/suites/camera_faults.yaml --jobs 2"
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from results_file import RESULTS_DIR, machine, provenance

from uvs_core.bench.report import summarize
from uvs_core.bench.results import latest_by_key, read_results


def written_at(path: Path) -> str:
    """When the last trial was written to a results file (not when it was published)."""
    return time.strftime("%Y-%m-%d %H:%M:%S UTC", time.gmtime(path.stat().st_mtime))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("results", type=Path, help="a `uvs bench` results file (JSON lines)")
    parser.add_argument("--command", required=True, help="the command that produced it, as run")
    parser.add_argument("--out", type=Path, help="default: benchmarks/results/<suite>.json")
    parser.add_argument("--commit", help="the commit whose code the trials ran, when it is not HEAD (older results)")
    parser.add_argument("--note", help="what a reader must know, e.g. which rows ran on which code")
    args = parser.parse_args()
    rows = list(latest_by_key(read_results(args.results)).values())
    suite = rows[0]["suite"]
    codes = sorted({row.get("code") or "not recorded" for row in rows})
    record = {
        "suite": suite, "command": args.command, "date": written_at(args.results),
        **({"commit": args.commit, "dirty": False} if args.commit else provenance()),
        "note": args.note,
        "code": codes,  # the digest of the code each trial ran (uvs bench's `code` column): one when all ran the same
        "machine": machine(), "trials": len(rows), "tables": summarize(rows),
    }
    out = args.out or RESULTS_DIR / f"{suite}.json"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(record, indent=1, default=float) + "\n")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
