"""Estimator update + controller command per control step, for every built-in estimator, on
paper-sized data (m = 8, n = 6), side by side with the paper-form baseline (Algorithm 1 over all
48 states with np.kron and numpy's pinv: uvs_core.testing.paper_kalman), alternating calls so
both see the same machine state. Not a timed test: numbers for the README.

    .venv/bin/python benchmarks/estimator_compute.py [--iterations 3000]

Each call pair is timed back to back (hot caches); the pipeline's own per-step numbers, with the
caches as a 50 Hz loop leaves them, are in `uvs bench` reports (est+ctrl ms/step).
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from results_file import write_results

from uvs_core.context import RunContext, seeded_rng
from uvs_core.records import ControlInput, Increment, JointState
from uvs_core.testing.conformance import LinearWorld
from uvs_core.testing.paper_kalman import paper_form_update
from uvs_plugins.estimators import ESTIMATORS
from uvs_plugins.proportional import Proportional


def measure(iterations: int) -> list[dict]:
    rng = np.random.default_rng(0)
    J_true = rng.normal(0, 300, (8, 6))
    joints = JointState(np.zeros(6), np.zeros(6), 0.0, 1)
    limits, ranges = np.full(6, 3.15), np.tile([-3.0, 3.0], (6, 1))
    f, f_star = rng.normal(300, 50, 8), np.full(8, 300.0)
    controller = Proportional.from_options(jacobian="mean")
    rows = []
    for cls in ESTIMATORS:
        estimator = cls()
        estimator.start_run(RunContext(0, seeded_rng(0, "estimator"), LinearWorld(J_true)))
        probes = [Increment.from_deltas(dq, J_true @ dq) for dq in estimator.probe_moves(6)]
        estimator.initialize(8, 6, probes)
        x, P = J_true.reshape(-1).copy(), np.eye(48)
        ours, paper = [], []
        q = np.zeros(6)
        for _ in range(iterations):
            dq = rng.normal(0, 0.01, 6)
            increment = Increment.between(q, J_true @ q, 0.0, q + dq, J_true @ (q + dq) + rng.normal(0, 0.03, 8), 0.04)
            q = q + dq
            started = time.perf_counter()
            estimate = estimator.update(increment)
            controller.command(ControlInput(f, f_star, estimate, joints, limits, ranges, 0.02, J_true))
            ours.append(time.perf_counter() - started)
            started = time.perf_counter()
            x, P = paper_form_update(x, P, increment.dq, increment.df, 1.0, 0.1)
            np.clip(0.5 * np.linalg.pinv(x.reshape(8, 6), rcond=1e-3) @ (f_star - f), -limits, limits)
            paper.append(time.perf_counter() - started)
        ours_ms, paper_ms = 1000 * np.array(ours[100:]), 1000 * np.array(paper[100:])
        rows.append({"estimator": cls.name, "p50": np.median(ours_ms), "p99": np.percentile(ours_ms, 99),
                     "paper_p50": np.median(paper_ms)})
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--iterations", type=int, default=3000)
    args = parser.parse_args()
    rows = measure(args.iterations)
    print("| estimator (+ proportional, mean J) | p50 ms | p99 ms | paper-form KF + pinv p50 ms (same run) | ratio |")
    print("|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['estimator']} | {r['p50']:.3f} | {r['p99']:.3f} | {r['paper_p50']:.3f} | "
              f"{r['p50'] / r['paper_p50']:.2f} |")
    write_results("estimator_compute", {"iterations": args.iterations, "ms_per_step": rows})


if __name__ == "__main__":
    main()
