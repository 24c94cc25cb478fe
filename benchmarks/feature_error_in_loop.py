"""The measured dots' error per control step in closed loop, projected model against rendered and
extracted, both against the simulator's truth: the fast pipeline of benchmarks/suites/agreement.yaml
on the same wide seeds on both worlds (the distribution the agreement table's trials see).

    .venv/bin/python benchmarks/feature_error_in_loop.py [--seeds 5]

Writes benchmarks/results/feature_error_in_loop.json: per world, the mean, std and quantiles of the per-coordinate
error (px) and of each dot's error distance, over every valid dot of every step, and the same
near the goal (measured error below 1 px), where the last fractions of a pixel are decided.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import tempfile
from pathlib import Path

import numpy as np
from results_file import write_results

from uvs_core.bench.agreement import WORLDS, world_trials
from uvs_core.bench.trials import run_trial
from uvs_core.host import PluginHost

SUITE = Path(__file__).resolve().parent / "suites" / "agreement.yaml"
QUANTILES = (0.5, 0.9, 0.99)


def step_errors(run_dir: Path) -> tuple[np.ndarray, np.ndarray]:
    """(k, 2) measured - true of every valid dot of every step, and whether its step was near the goal."""
    errors, near = [], []
    for line in (run_dir / "steps.jsonl").read_text(encoding="utf-8").splitlines():
        row = json.loads(line)
        valid = np.asarray(row["valid"], bool)
        diff = (np.asarray(row["f"], float) - np.asarray(row["truth"]["f"], float)).reshape(-1, 2)[valid]
        errors.append(diff)
        near += [row["error_px"] < 1.0] * len(diff)
    return np.vstack(errors), np.asarray(near, bool)


def summary(world: str, steps: str, errors: np.ndarray) -> dict:
    """One table row: the error's mean and std per axis and quantiles of |coordinate| and distance, px."""
    distance = np.hypot(errors[:, 0], errors[:, 1])
    row = {"world": world, "steps": steps, "dots": len(errors)}
    mean, std = errors.mean(axis=0), errors.std(axis=0)
    row.update(mean_u_px=float(mean[0]), mean_v_px=float(mean[1]), std_u_px=float(std[0]), std_v_px=float(std[1]))
    row.update({f"abs_coordinate_q{int(q * 100)}_px": float(np.quantile(np.abs(errors), q)) for q in QUANTILES})
    row.update({f"distance_q{int(q * 100)}_px": float(np.quantile(distance, q)) for q in QUANTILES})
    return row


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--seeds", type=int, default=5)
    args = parser.parse_args()
    table, host = [], PluginHost()
    with tempfile.TemporaryDirectory() as runs:
        for world in WORLDS:
            collected, near_goal = [], []
            for trial in world_trials(SUITE, host, world, args.seeds, ["fast"], Path(runs)):
                row = run_trial(dataclasses.replace(trial, keep_run="all"))
                errors, near = step_errors(Path(row["run_dir"]))
                collected.append(errors)
                near_goal.append(near)
            errors, near = np.vstack(collected), np.concatenate(near_goal)
            table += [summary(world, "all", errors), summary(world, "near goal", errors[near])]
            print(json.dumps(table[-2:]), flush=True)
    write_results("feature_error_in_loop", {"seeds": args.seeds, "variant": "fast", "table": table},
                  note="measured - true dot positions per control step in closed loop, every valid dot; near goal: "
                       "the steps with measured error below 1 px")


if __name__ == "__main__":
    main()
