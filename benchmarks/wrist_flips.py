"""Which runs a suite kept (its failed trials, `<results>-runs/`) ended with the wrist flipped:
the sign of joint 5 (q[4], the wrist's middle joint, whose zero is the wrist singularity) at the
start, at the end and at the goal joints, for each kept run. docs/eye-to-hand.md: a run that
reaches the goal image with the wrist flipped is one where J* describes another arm.

    .venv/bin/python benchmarks/wrist_flips.py bench-out/eye_to_hand-runs --name eye_to_hand_wrist
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import yaml
from results_file import write_results

from uvs_core.runtime.recorder import read_steps

WRIST = 4  # q[4]: joint 5


def kept_run(run_dir: Path) -> dict:
    rows = read_steps(run_dir)
    pipeline = yaml.safe_load((run_dir / "pipeline.yaml").read_text())
    goal = pipeline["task"]["desired"]["from_joints"]
    summary = json.loads((run_dir / "summary.json").read_text())
    start, end = rows[0]["q"][WRIST], rows[-1]["q"][WRIST]
    return {"run": str(run_dir.relative_to(run_dir.parents[2])), "converged": summary["converged"],
            "q5_start_rad": start, "q5_end_rad": end, "q5_goal_rad": goal[WRIST],
            "flipped_at_end": (end > 0) != (goal[WRIST] > 0)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("runs", type=Path, help="a suite's kept runs: <results>-runs/ (variant/scenario/seed)")
    parser.add_argument("--name", required=True, help="the results file: benchmarks/results/<name>.json")
    args = parser.parse_args()
    runs = [kept_run(path.parent) for path in sorted(args.runs.glob("*/*/*/steps.jsonl"))]
    write_results(args.name, {"kept_runs": runs})


if __name__ == "__main__":
    main()
