"""`uvs bench SUITE.yaml` and `uvs bench report RESULTS`: run a suite's missing trials with
progress, append their rows to the results file, then print the report."""

from __future__ import annotations

import math
import os
import shutil
import signal
import sys
import time
from pathlib import Path

from ..errors import ExitCode, UvsError
from ..host import PluginHost
from .engines import run_local, run_ray
from .provenance import suite_run
from .results import ResultsFile, latest_by_key, read_results
from .suite import load_suite
from .trials import expand

DEFAULT_OUT = Path("bench-out")


def add_arguments(parser) -> None:
    parser.add_argument("suite", metavar="SUITE.yaml | report",
                        help="a suite file to run, or `report` followed by a results file")
    parser.add_argument("results", nargs="?", type=Path, help="with `report`: the results file (.jsonl)")
    parser.add_argument("--jobs", type=int, default=os.cpu_count() or 1, help="parallel trials (default: cores)")
    parser.add_argument("--engine", choices=("local", "ray"), default="local",
                        help="local worker processes (default) or Ray tasks")
    parser.add_argument("--address", help="--engine ray: address of an existing Ray cluster (default: start a "
                        "local instance)")
    parser.add_argument("--out", type=Path, help="results file (default: bench-out/<suite name>.jsonl)")
    parser.add_argument("--retry-failed", action="store_true", help="run failed trials again instead of keeping them")
    parser.add_argument("--only", action="append", default=[], metavar="VARIANT|SCENARIO",
                        help="run only trials of these variants or scenarios (repeatable)")


def cmd_bench(args, host: PluginHost) -> int:
    from .report import exit_status, write_report
    if args.suite == "report":
        if args.results is None:
            raise UvsError("uvs bench report: give the results file, e.g. uvs bench report bench-out/wide.jsonl")
        print(write_report(args.results))
        return ExitCode.OK
    if args.results is not None:
        raise UvsError(f"uvs bench: unexpected argument {args.results}; "
                       f"did you mean `uvs bench report {args.results}`?")
    if args.jobs < 1:
        raise UvsError(f"--jobs must be at least 1, got {args.jobs}")
    loaded = load_suite(args.suite, host)
    signal.signal(signal.SIGTERM, _interrupt)  # `kill` stops the suite like Ctrl-C: finished rows are kept
    out = args.out or DEFAULT_OUT / f"{loaded.suite.name}.jsonl"
    runs_dir = out.parent / f"{out.stem}-runs"
    shutil.rmtree(runs_dir / ".running", ignore_errors=True)  # markers of trials a killed run left behind
    trials = _selected(expand(loaded, runs_dir), args.only, loaded)
    done = latest_by_key(read_results(out))
    todo = [t for t in trials if not _finished(done.get(t.key), t.spec, args.retry_failed)]
    print(f"uvs bench: {loaded.suite.name}: {len(trials)} trials, {len(trials) - len(todo)} already in {out}, "
          f"{len(todo)} to run on {args.engine} ({args.jobs} jobs)", file=sys.stderr)
    progress = BenchProgress(len(todo))
    results = ResultsFile(out)

    provenance = suite_run(Path(args.suite))

    def on_row(row: dict) -> None:
        row["baseline"], row["provenance"] = loaded.suite.baseline, provenance
        results.append(row)
        progress.finished(row)

    extra = {}
    try:
        if args.engine == "ray":
            extra = run_ray(todo, args.jobs, on_row, args.address)
        else:
            run_local(todo, args.jobs, on_row)
    except KeyboardInterrupt as exc:
        progress.close()
        print(f"uvs bench: interrupted; {progress.done} finished trials are in {out} (rerun to continue)",
              file=sys.stderr)
        return ExitCode.TERMINATED if str(exc) == TERMINATED else ExitCode.INTERRUPTED
    progress.close()
    if "startup_s" in extra:
        print(f"uvs bench: Ray start-up {extra['startup_s']:.1f} s", file=sys.stderr)
    current = {(t.key, t.spec) for t in trials}  # this suite, this code: not rows of an older run in the file

    def keep(row: dict) -> bool:
        return (row.get("key"), row.get("spec")) in current
    print(write_report(out, keep=keep))
    return exit_status([row for row in read_results(out) if keep(row)])


TERMINATED = "SIGTERM"


def _interrupt(signum, frame):
    raise KeyboardInterrupt(TERMINATED)


def _selected(trials: list, only: list[str], loaded) -> list:
    """The trials of the variants and scenarios named by --only (all without it)."""
    if not only:
        return trials
    names = {v.name for v in loaded.suite.variants} | {s.name for s in loaded.suite.scenarios}
    unknown = sorted(set(only) - names)
    if unknown:
        raise UvsError(f"--only {', '.join(unknown)}: not a variant or scenario of suite {loaded.suite.name!r}; "
                       f"variants: {', '.join(v.name for v in loaded.suite.variants)}; "
                       f"scenarios: {', '.join(s.name for s in loaded.suite.scenarios)}")
    return [t for t in trials if t.variant in only or t.scenario in only]


def _finished(row: dict | None, spec: str, retry_failed: bool) -> bool:
    return row is not None and row.get("spec") == spec and not (retry_failed and row.get("status") != "ok")


class BenchProgress:
    """done / failed / ETA on one line (rewritten on a terminal, every 10 s otherwise)."""

    def __init__(self, total: int, stream=None):
        self.total, self.done, self.failed = total, 0, 0
        self.stream = stream or sys.stderr
        self.tty = hasattr(self.stream, "isatty") and self.stream.isatty()
        self.started = time.perf_counter()
        self._last = -math.inf  # the first finished trial always gets its line

    def finished(self, row: dict) -> None:
        self.done += 1
        self.failed += row.get("status") != "ok"
        now = time.perf_counter()
        if self.tty or now - self._last > 10 or self.done == self.total:
            self._last = now
            rate = self.done / max(now - self.started, 1e-9)
            eta = (self.total - self.done) / rate  # rate > 0: done >= 1
            line = (f"[{self.done}/{self.total}] failed {self.failed}  last {row['key']}: "
                    f"{'ok' if row.get('success') else row.get('status') if row.get('status') != 'ok' else 'no'}  "
                    f"ETA {_duration(eta)}")
            self.stream.write(("\r" + line.ljust(100)) if self.tty else line + "\n")
            self.stream.flush()

    def close(self) -> None:
        if self.tty and self.done:
            self.stream.write("\n")


def _duration(seconds: float) -> str:
    minutes, seconds = divmod(int(seconds), 60)
    hours, minutes = divmod(minutes, 60)
    return f"{hours}h{minutes:02d}m" if hours else f"{minutes}m{seconds:02d}s"
