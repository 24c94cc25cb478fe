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
import math
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import tracking_bench  # noqa: E402
from results_file import write_results  # noqa: E402

from uvs_core.host import PluginHost  # noqa: E402

# (state noise px/rad per update, dither amplitude as a fraction of ||u||, dither period s)
SETTINGS = [(40.0, 0.1, 0.04), (150.0, 0.07, 0.04), (500.0, 0.02, 0.2), (2000.0, 0.015, 0.2),
            (3000.0, 0.0175, 0.2), (5000.0, 0.02, 0.2)]
CASES = [(10, 0), (30, 0), (60, 0), (100, 0), (30, 66), (100, 66)]  # (px/s, added latency ms)


def setting_cell(state_noise: float, amplitude: float, period_s: float) -> str:
    """Registers the setting as a tracking_bench cell (run_cell looks cells up by name) and names it."""
    name = f"dither_sn{state_noise:g}_a{amplitude:g}_p{period_s:g}"
    tracking_bench.CELLS[name] = [f"excitation.amplitude={amplitude}", f"excitation.period_s={period_s}",
                                  "excitation.fade_below_px=0", f"estimator.state_noise={state_noise}"]
    return name


def median_rms(rows: list[dict]) -> float:
    """A run that never settled counts as worse than every run that did."""
    return float(np.median([math.inf if r["rms_error_px"] is None else r["rms_error_px"] for r in rows]))


def summary(rows: list[dict], cells: list[str]) -> list[dict]:
    table = []
    for speed, latency in CASES:
        case = [r for r in rows if (r["speed_px_s"], r["latency_ms"]) == (speed, latency)]
        oracle = median_rms([r for r in case if r["cell"] == "oracle"])
        for cell in cells:
            runs = [r for r in case if r["cell"] == cell]
            rms = median_rms(runs)
            table.append({"cell": cell, "speed_px_s": speed, "latency_ms": latency, "runs": len(runs),
                          "rms_error_px_median": rms if math.isfinite(rms) else None,
                          "rms_over_oracle": rms / oracle if math.isfinite(rms / oracle) else None,
                          "J_hat_error_median": float(np.median([r["J_hat_error_median"] for r in runs])),
                          "never_settled": sum(r["rms_error_px"] is None for r in runs),
                          "lost_track_events": sum(r["lost_track_events"] for r in runs)})
    return table


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--seeds", type=int, default=4)
    args = parser.parse_args()
    cells = ["ff", "oracle", *(setting_cell(*setting) for setting in SETTINGS)]
    host, rows = PluginHost(), []
    with tempfile.TemporaryDirectory() as runs:
        for speed, latency in CASES:
            for cell in cells:
                for seed in range(args.seeds):
                    rows.append(tracking_bench.run_cell(host, speed, latency, cell, seed, Path(runs)))
                    tracking_bench.print_row(rows[-1], "speed_px_s", "latency_ms", "cell", "rms_error_px",
                                             "J_hat_error_median", "lost_track_events")
    write_results("tracking_dither", {"pipeline": "examples/track_moving.yaml", "seeds": args.seeds,
                                      "settings": [{"cell": cell, "estimator.state_noise": s, "excitation.amplitude": a,
                                                    "excitation.period_s": p}
                                                   for cell, (s, a, p) in zip(cells[2:], SETTINGS, strict=True)],
                                      "summary": summary(rows, cells), "rows": rows})


if __name__ == "__main__":
    main()
