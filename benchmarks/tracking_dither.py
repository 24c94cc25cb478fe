"""The dither trade-off of docs/tracking.md: how much a dither (persistent excitation) and a faster
random walk of tracking_kalman's J buy in J_hat error along the path, and what they cost in
tracking error. `ff` (no dither) and the oracle beside a few dither settings, on the cases that
bound the trade-off: 10, 30, 60 and 100 px/s with no added latency, and 30 and 100 px/s with
66 ms. Lockstep on the projection backend, each cell's target starting 0.56 s after its first
control step (benchmarks/tracking_bench.py's runs).

    nice -n 10 python benchmarks/tracking_dither.py [--seeds 4]

writes benchmarks/results/tracking_dither.json: per setting and case the median RMS after
settling (over the oracle's), the median J_hat error, the runs that never settled and the
lost-track events.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import tracking_bench  # noqa: E402
from results_file import write_results  # noqa: E402

from uvs_core.host import PluginHost  # noqa: E402

# (state noise px/rad per update, dither amplitude as a fraction of ||u||, dither period s); the
# bench's own ff_excited (state noise 3000, 0.0175, 0.2 s) runs beside them under its name
SETTINGS = [(40.0, 0.1, 0.04), (150.0, 0.07, 0.04), (500.0, 0.02, 0.2), (2000.0, 0.015, 0.2),
            (5000.0, 0.02, 0.2)]
CASES = [(10, 0), (30, 0), (60, 0), (100, 0), (30, 66), (100, 66)]  # (px/s, added latency ms)


def setting_cell(state_noise: float, amplitude: float, period_s: float) -> str:
    """Registers the setting as a tracking_bench cell (run_cell looks cells up by name) and names it."""
    name = f"dither_sn{state_noise:g}_a{amplitude:g}_p{period_s:g}"
    tracking_bench.CELLS[name] = [f"excitation.amplitude={amplitude}", f"excitation.period_s={period_s}",
                                  "excitation.fade_below_px=0", f"estimator.state_noise={state_noise}"]
    return name


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--seeds", type=int, default=4)
    args = parser.parse_args()
    cells = ["ff", "oracle", "ff_excited", *(setting_cell(*setting) for setting in SETTINGS)]
    host, rows = PluginHost(), []
    with tempfile.TemporaryDirectory() as runs:
        for speed, latency in CASES:
            for cell in cells:
                for seed in range(args.seeds):
                    rows.append(tracking_bench.run_cell(host, speed, latency, cell, seed, Path(runs)))
                    tracking_bench.print_row(rows[-1], "speed_px_s", "latency_ms", "cell", "rms_error_px",
                                             "J_hat_error_median", "lost_track_events")
    tracking_bench.check_matched_starts(rows)
    write_results("tracking_dither", {"pipeline": "examples/track_moving.yaml", "seeds": args.seeds,
                                      "cells": {cell: tracking_bench.CELLS[cell] for cell in cells},
                                      "summary": tracking_bench.summary(rows, cells), "rows": rows})


if __name__ == "__main__":
    main()
