"""The projection backend against the renderer, trial by trial (uvs_core/bench/agreement.py):
benchmarks/suites/agreement.yaml's variants on the same wide seeds on both worlds (CPU seconds per
trial measured in the process that ran it, one core each).

    .venv/bin/python benchmarks/agreement.py [--seeds 50] [--variants fast oracle ...] [--jobs 2]

Each finished trial's row, with the commit it ran on, is appended to --rows (default
benchmarks/results/agreement_rows.jsonl, committed: a run spread over several sessions resumes
from a clean checkout where the last one stopped); benchmarks/results/agreement.json is written
once every trial asked for has its row on both worlds. The issue's size, 50 seeds x 6 variants, needs ~300
rendered trials: ~3 h of one core.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import tempfile
import time
from pathlib import Path

from results_file import RESULTS_DIR, provenance, write_results

from uvs_core.bench.agreement import TOLERANCE, WORLDS, compare, world_trials
from uvs_core.bench.trials import Trial, run_trial
from uvs_core.host import PluginHost

SUITE = Path(__file__).resolve().parent / "suites" / "agreement.yaml"
KEEP = ("variant", "scenario", "seed", "spec", "success", "time_to_converge_s", "J_hat_error_median", "steps", "cpu_s",
        "status", "error")


def key(world: str, row: dict) -> tuple:
    return world, row["variant"], row["scenario"], row["seed"]


def read_rows(path: Path) -> dict[tuple, dict]:
    """The rows already measured, by (world, variant, scenario, seed), the last of each; a torn
    last line is dropped."""
    done = {}
    if path.exists():
        for line in path.read_text(encoding="utf-8").splitlines():
            try:
                entry = json.loads(line)
            except json.JSONDecodeError:
                continue
            done[key(entry["world"], entry["row"])] = entry["row"]
    return done


def measured(job: tuple[str, Trial, dict]) -> tuple[str, dict]:
    world, trial, code = job
    started = time.process_time()
    row = run_trial(trial)
    row["cpu_s"] = time.process_time() - started
    return world, {**{k: row.get(k) for k in KEEP}, **code}


def measure_missing(trials: list[tuple[str, Trial]], done: dict[tuple, dict], args, code: dict) -> None:
    """Run the trials without a row of their spec in `done` (a row of another spec, i.e. other code
    or options, is stale), appending each row to args.rows as it finishes."""
    todo = [(world, t, code) for world, t in trials if done.get(key(world, vars(t)), {}).get("spec") != t.spec]
    print(f"{len(trials) - len(todo)} of {len(trials)} trials already measured in {args.rows.name}; "
          f"{len(todo)} to run", flush=True)
    # the rendered trials first, the slowest variant first, so that the last minutes are not one long trial alone
    todo.sort(key=lambda job: (job[0] != "rendered", job[1].variant != "paper"))
    with args.rows.open("a", encoding="utf-8") as out, multiprocessing.get_context("spawn").Pool(args.jobs) as pool:
        for n, (world, row) in enumerate(pool.imap_unordered(measured, todo), 1):
            out.write(json.dumps({"world": world, "row": row}) + "\n")
            out.flush()
            done[key(world, row)] = row
            outcome = f"converged in {row['time_to_converge_s']:.2f} s" if row.get("success") else "failed"
            print(f"[{n}/{len(todo)}] {world} {row['variant']} seed {row['seed']}: {outcome}, "
                  f"{row['cpu_s']:.1f} s CPU", flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--seeds", type=int, default=50)
    parser.add_argument("--variants", nargs="*", help="default: every variant of the suite")
    parser.add_argument("--jobs", type=int, default=1, help="trials at a time, one process each")
    parser.add_argument("--rows", type=Path, default=RESULTS_DIR / "agreement_rows.jsonl")
    args = parser.parse_args()
    host, done = PluginHost(), read_rows(args.rows)
    with tempfile.TemporaryDirectory() as runs:  # keep_runs none: only the running markers go here
        trials = [(world, t) for world in WORLDS
                  for t in world_trials(SUITE, host, world, args.seeds, args.variants, Path(runs))]
        measure_missing(trials, done, args, provenance())
    rows = {world: [done[key(w, vars(t))] for w, t in trials if w == world] for world in WORLDS}
    table = compare(rows)
    for variant, entry in table.items():
        r, p = entry["rendered"], entry["projected"]
        print(f"{variant:14s} success {r['successes']}/{p['successes']} of {entry['trials']}  time "
              f"{r['median_time_s']}/{p['median_time_s']} s (paired {entry['paired_median_time_relative']})  "
              f"J err {r['median_J_hat_error']}/{p['median_J_hat_error']}  speedup {entry['speedup']}  "
              f"agrees {entry['agrees']}")
    write_results("agreement", {"seeds": args.seeds, "tolerance": TOLERANCE, "table": table, "trials": rows},
                  note="rendered / projected per variant on the same wide seeds; CPU seconds per trial each in "
                       "its own process, one core; rows from " + args.rows.name)


if __name__ == "__main__":
    main()
