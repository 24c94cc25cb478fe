"""Where a projected trial's CPU time goes: one fast-pipeline trial on the projection backend
(wide seed 0, no run directory kept) under cProfile, its time split by the parts of a step.

    .venv/bin/python benchmarks/projected_cost.py [--seed 0]

Writes benchmarks/results/projected_cost.json. cProfile slows Python calls: the split is a
ratio; `cpu_s_unprofiled` is the trial's cost without it.
"""

from __future__ import annotations

import argparse
import cProfile
import dataclasses
import pstats
import tempfile
import time
from pathlib import Path

from results_file import write_results

from uvs_core.bench.suite import load_suite
from uvs_core.bench.trials import expand, run_trial
from uvs_core.host import PluginHost

SUITE = Path(__file__).resolve().parent / "suites" / "agreement.yaml"
# (part, the function whose cumulative time it is), the parts of a step (docs/architecture.md)
PARTS = [("camera (projection, error model)", "camera.py", "read"),
         ("arm drives (10 physics steps)", "arm.py", "advance"),
         ("record: the row (with ground truth) and its serialisation", "step_rows.py", "record"),
         ("features + sampler", "sampler.py", "sample"),
         ("estimator", "estimator_feed.py", "offer"),
         ("controller + guard", "servo_run.py", "command"),
         ("reading the record back", "recorder.py", "read_steps")]


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    loaded = load_suite(SUITE, PluginHost())
    loaded.suite = loaded.suite.model_copy(update={"world": "projected", "trials": args.seed + 1})
    with tempfile.TemporaryDirectory() as runs:
        trial = next(t for t in expand(loaded, Path(runs)) if t.variant == "fast" and t.seed == args.seed)
        split = {}
        for keep in ("none", "failed"):  # rows in memory; rows to steps.jsonl (the run directory kept if failed)
            chosen = dataclasses.replace(trial, keep_run=keep)
            run_trial(chosen)  # imports, caches
            started = time.process_time()
            row = run_trial(chosen)
            unprofiled = time.process_time() - started
            profile = cProfile.Profile()
            profile.runcall(run_trial, chosen)
            stats = pstats.Stats(profile).stats  # type: ignore[attr-defined]
            total = sum(entry[2] for entry in stats.values())
            parts = {name: sum(entry[3] for (file, _, function), entry in stats.items()
                               if file.endswith(module) and function == function_name)
                     for name, module, function_name in PARTS}
            whole = max(entry[3] for (file, _, function), entry in stats.items() if function == "run_trial")
            parts["the rest (loop, judge, session, probes)"] = whole - sum(parts.values())
            parts["of the record: ground truth"] = sum(entry[3] for (file, _, function), entry in stats.items()
                                                       if file.endswith("world.py") and function == "ground_truth")
            split[keep] = {"steps": row["steps"], "cpu_s_unprofiled": unprofiled,
                           "cpu_s_per_1000_steps": 1000 * unprofiled / row["steps"],
                           "profiled_s": whole, "profiled_total_s": total,
                           "share": {name: value / whole for name, value in parts.items()}}
            print(keep, f"{unprofiled:.2f} s for {row['steps']} steps")
            for name, share in split[keep]["share"].items():
                print(f"  {name:40s} {share:6.1%}")
    write_results("projected_cost", split, note="one fast trial, wide seed 0, projection backend; shares of the "
                  "profiled trial's CPU time")


if __name__ == "__main__":
    main()
