"""What the live view costs the realtime schedule: the paper pipeline (examples/four_dots.yaml,
schedule.mode=realtime, camera.avi off) run in pairs, without and with `--view --view-save`
(the recording both served for viewers and written to a file), alternating which goes first.
Reports per run the controller's p99 jitter and deadline misses, the logging thread's CPU time
per step and what it dropped; then the ratio of the medians (with / without).

    .venv/bin/python benchmarks/view_bench.py                  # 3 pairs of 750-step runs (~3 min)
    .venv/bin/python benchmarks/view_bench.py --pairs 5 --steps 1500

On 2 shared cores other processes change every number: the load average is printed with them.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import socket
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PAPER = ROOT / "examples" / "four_dots.yaml"
OVERRIDES = ["schedule.mode=realtime", "record.plots=false", "record.progress=false", "schedule.probe_duration_s=0.2"]
VIEW_LINE = re.compile(r"view: logged (\d+) steps and (\d+) frames, ([\d.]+) ms CPU per step "
                       r".*dropped \(queue full\): (\d+)")


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def run(work: Path, name: str, steps: int, view: bool, extra: list[str]) -> dict:
    args = [sys.executable, "-m", "uvs_core.cli", "run", str(PAPER)]
    for override in [*OVERRIDES, *extra, f"task.max_steps={steps}", f"record.dir={work}", f"record.name={name}"]:
        args += ["--set", override]
    if view:
        args += ["--view", "--view-port", str(free_port()), "--view-save", str(work / f"{name}.rrd")]
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}  # serve, spawn nothing
    process = subprocess.run(args, capture_output=True, text=True, cwd=ROOT, env=env, timeout=900, check=False)
    summary_file = work / name / "summary.json"
    if not summary_file.exists():
        raise RuntimeError(f"uvs run failed (exit {process.returncode}):\n{process.stderr[-2000:]}")
    summary = json.loads(summary_file.read_text())
    controller = summary["schedule_timing"]["threads"]["controller"]
    row = {"run": name, "view": "yes" if view else "no", "steps": summary["steps"], "end": summary["end_reason"][:50],
           "ctrl jitter p99 ms": controller["jitter_p99_ms"],
           "ctrl misses": f"{controller['deadline_misses']}/{controller['ticks']}",
           "load": " ".join(f"{v:.2f}" for v in os.getloadavg())}
    match = VIEW_LINE.search(process.stdout)
    if view:
        if match is None:
            raise RuntimeError(f"no view line in the output of {name}:\n{process.stdout[-2000:]}")
        row.update({"view ms CPU/step": float(match[3]), "view dropped": int(match[4]),
                    "rrd MB": round((work / f"{name}.rrd").stat().st_size / 1e6, 1)})
    return row


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--pairs", type=int, default=3)
    parser.add_argument("--steps", type=int, default=750, help="control steps per run (50 Hz)")
    parser.add_argument("--keep", type=Path, help="keep the run directories here")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY.PATH=VALUE",
                        help="extra override for every run, e.g. --set schedule.rate_factor=0.5 (repeatable)")
    args = parser.parse_args()
    work = args.keep or Path(tempfile.mkdtemp(prefix="uvs-view-bench-"))
    work.mkdir(parents=True, exist_ok=True)
    print(f"load average at start: {' '.join(f'{v:.2f}' for v in os.getloadavg())} ({os.cpu_count()} CPUs)", flush=True)
    rows = []
    for pair in range(args.pairs):
        order = (False, True) if pair % 2 == 0 else (True, False)
        for view in order:
            rows.append(run(work, f"pair{pair}-{'view' if view else 'plain'}", args.steps, view, args.overrides))
            print(f"  {rows[-1]}", flush=True)
    print(f"load average at end: {' '.join(f'{v:.2f}' for v in os.getloadavg())}")
    with_view = [r["ctrl jitter p99 ms"] for r in rows if r["view"] == "yes"]
    without = [r["ctrl jitter p99 ms"] for r in rows if r["view"] == "no"]
    cost = [r["view ms CPU/step"] for r in rows if r["view"] == "yes"]
    print(f"\ncontroller jitter p99, median of {args.pairs}: without view {statistics.median(without):.3f} ms, "
          f"with view {statistics.median(with_view):.3f} ms, "
          f"ratio {statistics.median(with_view) / statistics.median(without):.2f}")
    print(f"logging thread CPU per step (rows and frames): median {statistics.median(cost):.2f} ms")
    print(f"run directories: {work}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
