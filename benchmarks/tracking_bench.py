"""The tracking table (docs/tracking.md): examples/track_moving.yaml at target image speeds of about
10, 30, 60 and 100 px/s (the board at 1/1200 of that in m/s: 0.5 m below a 600 px focal length),
with added camera latency 0 / 33 / 66 ms (the fault camera's latency, on from the first frame), and
four estimator + law cells: `ff` (tracking_kalman, feed-forward), `no_ff` (today's pipeline: the
kalman filter and the plain proportional law), `oracle` (the true J and target velocity, fed
forward) and `ff_excited` (ff with a dither for the estimator: the J_hat error along the path),
each with the target starting to move 0.56 s after its first control step. Lockstep on the
projection backend, so each run is deterministic; then a realtime run of the 30 px/s case (ff and
the oracle).

    nice -n 10 python benchmarks/tracking_bench.py [--seeds 5] [--speeds 10 30 60 100]

writes benchmarks/results/tracking.json: per run the tracking score and the median J_hat error,
and a summary per speed, latency and cell (medians over the seeds, RMS over the oracle's).
"""

from __future__ import annotations

import argparse
import functools
import json
import math
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from results_file import write_results  # noqa: E402

from uvs_core.config.load import load_pipeline  # noqa: E402
from uvs_core.host import PluginHost  # noqa: E402
from uvs_core.runtime.recorder import read_steps  # noqa: E402
from uvs_core.runtime.runner import run_pipeline  # noqa: E402

EXAMPLE = Path(__file__).resolve().parent.parent / "examples" / "track_moving.yaml"
PX_S_PER_M_S = 1200.0  # measured: 0.025 m/s -> 30.0 px/s at the goal view
# Every cell's target starts moving this long after its first control step, so each tracks the
# same motion for the same time: the cells' exploratory moves last differently long (the oracle
# makes none; camera latency draws them out), and the example's start_s (4 s) assumes its own 3.44 s.
MOTION_AFTER_FIRST_STEP_S = 0.56
CELLS = {"ff": [],
         "no_ff": ["estimator={type: kalman, measurement_noise_px: 0.05}", "controller.feed_forward=false"],
         "oracle": ["estimator={type: tracking_oracle}"],
         # ff with a slow dither (persistent excitation) and a fast random walk of J: a constant-velocity
         # track moves the joints along one direction only, so without it J_hat learns nothing of
         # how J changes along the path (docs/tracking.md; the settings compared: tracking_dither.py)
         "ff_excited": ["excitation.amplitude=0.0175", "excitation.period_s=0.2", "excitation.fade_below_px=0",
                        "estimator.state_noise=3000"]}
REALTIME_SPEED_PX_S = 30  # the realtime run's case: ff and the oracle, no added latency


def cell_pipeline(host, speed_px_s: float, latency_ms: int, cell: str, seed: int, runs: Path, name: str,
                  *extra: str):
    overrides = [f"arm.world.target_motion.velocity_m_s=[0.0, {speed_px_s / PX_S_PER_M_S:.6f}]",
                 f"schedule.seed={seed}", f"record.dir={runs}", f"record.name={name}", "record.progress=false",
                 *CELLS[cell], *extra]
    if latency_ms:
        overrides += ["faults.camera.latency.rate=1.0", f"faults.camera.latency.delay_s={latency_ms / 1000}",
                      "faults.camera.latency.duration_s=1000"]
    return load_pipeline(EXAMPLE, host, overrides)


@functools.cache
def first_step_s(host, latency_ms: int, cell: str, seed: int, runs: Path) -> float:
    """When the cell's first control step comes (after its goal image and exploratory moves): one
    control period of tracking a still target."""
    pipeline = cell_pipeline(host, 0.0, latency_ms, cell, seed, runs, f"first_{cell}_{latency_ms}_{seed}",
                             "task.track.duration_s=0.02")
    return float(read_steps(run_pipeline(pipeline, progress_stream=None).run_dir)[0]["t"])


def run_cell(host, speed_px_s: float, latency_ms: int, cell: str, seed: int, runs: Path,
             mode: str = "lockstep") -> dict:
    start_s = first_step_s(host, latency_ms, cell, seed, runs) + MOTION_AFTER_FIRST_STEP_S
    pipeline = cell_pipeline(host, speed_px_s, latency_ms, cell, seed, runs,
                             f"{cell}_{speed_px_s:g}_{latency_ms}_{seed}_{mode}",
                             f"arm.world.target_motion.start_s={start_s}", f"schedule.mode={mode}")
    result = run_pipeline(pipeline, progress_stream=None)
    rows = read_steps(result.run_dir)
    truthful = [r for r in rows if r.get("truth")]
    truth = [r["truth"] for r in truthful]
    v = np.array([t["target_image_velocity_px_s"] for t in truth])
    speed = np.linalg.norm(v.reshape(len(v), -1, 2), axis=2).mean(axis=1)
    moving = speed > 0.5 * speed_px_s
    if not moving.any():
        raise SystemExit(f"{cell} at {speed_px_s} px/s, {latency_ms} ms: the target never moved in the run")
    return {"speed_px_s": speed_px_s, "latency_ms": latency_ms, "cell": cell, "seed": seed, "mode": mode,
            "exit_code": result.exit_code, "end_reason": result.summary["end_reason"],
            "true_image_speed_px_s": float(np.median(speed[moving])),
            "motion_starts_after_first_step_s": round(float(truthful[int(np.argmax(moving))]["t"] - rows[0]["t"]), 3),
            "J_hat_error_median": float(np.median([t["J_hat_error"] for t in truth])),
            "record_lines_lost": max(0, result.summary["steps"] - len(rows)),
            **result.summary["tracking"]}


def print_row(row: dict, *keys: str) -> None:
    print(json.dumps({k: row[k] for k in keys}), flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--speeds", type=float, nargs="+", default=[10, 30, 60, 100])
    parser.add_argument("--latencies", type=int, nargs="+", default=[0, 33, 66])
    args = parser.parse_args()
    host = PluginHost()
    rows = []
    with tempfile.TemporaryDirectory() as runs:
        for speed in args.speeds:
            for latency in args.latencies:
                for cell in CELLS:
                    for seed in range(args.seeds):
                        rows.append(run_cell(host, speed, latency, cell, seed, Path(runs)))
                        print_row(rows[-1], "speed_px_s", "latency_ms", "cell", "rms_error_px", "rms_error_all_px",
                                  "max_error_px", "lost_track_events", "J_hat_error_median")
        # realtime: the first step comes when the wall clock says, so its start is not matched as closely
        for cell in ("ff", "oracle"):
            rows.append(run_cell(host, REALTIME_SPEED_PX_S, 0, cell, 0, Path(runs), mode="realtime"))
            print_row(rows[-1], "mode", "cell", "rms_error_px", "lost_track_events")
    check_matched_starts(rows)
    write_results("tracking", {"pipeline": "examples/track_moving.yaml", "seeds": args.seeds,
                               "summary": summary(rows), "rows": rows})


def check_matched_starts(rows: list[dict]) -> None:
    """Every lockstep run's target started as long after its first control step (a run whose
    start was not matched would track a different stretch of the motion)."""
    starts = {row["motion_starts_after_first_step_s"] for row in rows if row["mode"] == "lockstep"}
    if max(starts) - min(starts) > 0.021:  # a control period, with rounding
        raise SystemExit(f"the target started moving at different times into the cells' runs: {sorted(starts)} s")


def summary(rows: list[dict], cells: list[str] | None = None) -> list[dict]:
    """Per lockstep speed, latency and cell (default: every cell of CELLS), the medians over the
    seeds, and the RMS over the oracle's (the issue's target: at most 1.5 with feed-forward and no
    added latency). A run that never settled has no RMS after settling: it counts as worse than
    every run that did (a median or maximum that lands on one is null) and is counted in
    `never_settled`."""
    def by_cell(speed, latency):
        return {cell: [r for r in rows if (r["mode"], r["speed_px_s"], r["latency_ms"], r["cell"]) ==
                       ("lockstep", speed, latency, cell)] for cell in (cells or CELLS)}

    def rms_values(cell_rows):
        return [math.inf if r["rms_error_px"] is None else r["rms_error_px"] for r in cell_rows]

    def finite(x: float) -> float | None:
        return x if math.isfinite(x) else None

    table = []
    for speed, latency in sorted({(r["speed_px_s"], r["latency_ms"]) for r in rows if r["mode"] == "lockstep"}):
        cell_runs = by_cell(speed, latency)
        oracle_rms = float(np.median(rms_values(cell_runs["oracle"])))
        for cell, cell_rows in cell_runs.items():
            values = rms_values(cell_rows)
            rms = float(np.median(values))
            table.append({"speed_px_s": speed, "latency_ms": latency, "cell": cell, "runs": len(cell_rows),
                          "rms_error_px_median": finite(rms), "rms_error_px_max": finite(max(values)),
                          "rms_over_oracle": finite(rms / oracle_rms) if math.isfinite(oracle_rms) else None,
                          "never_settled": sum(r["rms_error_px"] is None for r in cell_rows),
                          "J_hat_error_median": float(np.median([r["J_hat_error_median"] for r in cell_rows])),
                          "lost_track_events": sum(r["lost_track_events"] for r in cell_rows)})
    return table


if __name__ == "__main__":
    main()
