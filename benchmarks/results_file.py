"""The small JSON file a benchmark leaves under benchmarks/results/, so that a number in the README
can be traced to the run that measured it: what was measured, with the date, the machine (and its
load average, which moves every timing on 2 shared cores), the commit and the command.

    from results_file import write_results
    write_results("serial", {"latency": rows, ...})        # -> benchmarks/results/serial.json
"""

from __future__ import annotations

import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

RESULTS_DIR = Path(__file__).resolve().parent / "results"
ROOT = RESULTS_DIR.parent.parent  # the checkout: git's pathspecs below are relative to it


def git(*args: str) -> str:
    try:
        return subprocess.run(["git", *args], capture_output=True, text=True, check=True,
                              cwd=ROOT).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def machine() -> dict:
    return {"system": platform.platform(), "processor": platform.processor() or platform.machine(),
            "cpus": os.cpu_count(), "python": platform.python_version()}


def provenance() -> dict:
    """The commit the code came from, and whether uvs_core/ or plugins/ had changes on top of it."""
    return {"commit": git("rev-parse", "--short", "HEAD"),
            "dirty": bool(git("status", "--porcelain", "--", "uvs_core", "plugins"))}


def write_results(name: str, results: dict, note: str | None = None) -> Path:
    """Write `results` (JSON-able; numpy numbers become floats) with their provenance; returns the path."""
    record = {"benchmark": name,
              "command": " ".join(["python", *(os.path.relpath(a) if a == sys.argv[0] else a for a in sys.argv)]),
              "date": time.strftime("%Y-%m-%d %H:%M:%S UTC", time.gmtime()), **provenance(),
              "machine": {**machine(), "load_average_at_end": round(os.getloadavg()[0], 2)},
              "note": note, "results": results}
    path = RESULTS_DIR / f"{name}.json"
    path.write_text(json.dumps(record, indent=1, default=float) + "\n")
    print(f"results written to {os.path.relpath(path)}")
    return path
