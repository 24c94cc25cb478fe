"""Success rate over seeded random start poses, on the real pipeline (SAPIEN rendering,
white_blobs, kalman, proportional, lockstep), with uvs's stall recovery and, side by side on
the same starts, the paper's method without it (--baseline).

    .venv/bin/python benchmarks/random_starts.py --trials 50 --jobs 2 [--baseline 10]

Start distribution: plugins/sapien_sim/scenario.py random_start (roll U(-100, 100) deg about the
optical axis, U(0.10, 0.35) m farther, +-0.05 m lateral, tilt U(0, 10) deg, all dots >= 30 px
inside the image), seeds 0..trials-1. Writes bench-out/random_starts.json and prints a table.
"""

from __future__ import annotations

import argparse
import json
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

EXAMPLE = "examples/four_dots.yaml"
OUT = Path("bench-out")


def start_for(seed: int) -> list[float]:
    from uvs_plugins.sapien_sim.scenario import PAPER_DESIRED_JOINTS, random_start, scenario_truth
    geometry, truth = scenario_truth()
    return random_start(geometry, truth, np.random.default_rng(seed), PAPER_DESIRED_JOINTS).tolist()


def trial(args: tuple[int, str, list[str]]) -> dict:
    from uvs_core.config import load_pipeline
    from uvs_core.host import PluginHost
    from uvs_core.runtime.runner import run_pipeline
    seed, variant, extra = args
    q0 = start_for(seed)
    overrides = [f"task.start.joints={q0}", f"record.dir={OUT / variant}", f"record.name=seed{seed:03d}",
                 "record.plots=false", "record.progress=false", f"schedule.seed={seed}", *extra]
    result = run_pipeline(load_pipeline(EXAMPLE, PluginHost(), overrides))
    s = result.summary
    return {"seed": seed, "variant": variant, "converged": s["converged"], "steps": s["steps"],
            "final_error_px": s["final_error_px"], "final_true_error_px": s["final_true_error_px"],
            "reprobes": len(s.get("reprobes", [])), "wall_time_s": s["wall_time_s"], "end_reason": s["end_reason"]}


def success(row: dict) -> bool:
    return bool(row["converged"] and (row["final_true_error_px"] or 1e9) < 0.1)


def table(rows: list[dict], variant: str) -> str:
    mine = [r for r in rows if r["variant"] == variant]
    if not mine:
        return ""
    ok = [r for r in mine if success(r)]
    med = lambda key, rs: float(np.median([r[key] for r in rs])) if rs else float("nan")
    return (f"| {variant} | {len(mine)} | {100 * len(ok) / len(mine):.0f} % | {med('steps', ok):.0f} | "
            f"{med('final_true_error_px', ok):.4f} | {med('reprobes', mine):.0f} | {med('wall_time_s', mine):.0f} s |")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=50)
    parser.add_argument("--baseline", type=int, default=0, help="also run the first N seeds without stall recovery")
    parser.add_argument("--jobs", type=int, default=2)
    args = parser.parse_args()
    jobs = [(seed, "uvs", []) for seed in range(args.trials)]
    jobs += [(seed, "paper", ["schedule.reprobe_on_stall=false"]) for seed in range(args.baseline)]
    start, rows = time.perf_counter(), []
    with ProcessPoolExecutor(args.jobs) as pool:
        for row in pool.map(trial, jobs):
            rows.append(row)
            print(f"{row['variant']:5s} seed {row['seed']:3d}: {'ok ' if success(row) else 'FAIL'} steps {row['steps']:5d} "
                  f"true {row['final_true_error_px'] or float('nan'):.4f} px reprobes {row['reprobes']}", flush=True)
    OUT.mkdir(exist_ok=True)
    (OUT / "random_starts.json").write_text(json.dumps(rows, indent=1))
    print(f"\n{len(jobs)} runs in {time.perf_counter() - start:.0f} s\n")
    print("| variant | trials | success (converged, true < 0.1 px) | median steps | median true error px | median re-probes | median wall per run |")
    print("|---|---|---|---|---|---|---|")
    for variant in ("uvs", "paper"):
        print(table(rows, variant))


if __name__ == "__main__":
    main()
