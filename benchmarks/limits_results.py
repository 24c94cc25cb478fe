"""Summarises a near_limits or large_rotation bench results file into benchmarks/results/<suite>.json:
success per variant and scenario, how long a blocked run was held before it ended or unwound,
and (from the kept runs) the camera's largest retreat along the goal's optical axis.

    python benchmarks/limits_results.py bench-out/near_limits.jsonl
    python benchmarks/limits_results.py bench-out/large_rotation.jsonl
"""

from __future__ import annotations

import collections
import json
import re
import sys
from pathlib import Path

import numpy as np
from results_file import write_results

from uvs_core.bench.results import read_results


def retreat_m(run_dir: Path) -> float | None:
    """The camera's largest move away from the board along the goal's optical axis beyond where
    it started, m (from the ground truth of each step)."""
    goal = json.loads((run_dir / "goal.json").read_text()).get("truth")
    steps = run_dir / "steps.jsonl"
    if goal is None or not steps.exists():
        return None
    goal_pose = np.asarray(goal["cam2world"])
    axis, origin = goal_pose[:3, 2], goal_pose[:3, 3]
    back = [-(np.asarray(json.loads(line)["truth"]["cam2world"])[:3, 3] - origin) @ axis
            for line in steps.read_text().splitlines()]
    return float(max(back) - back[0])


def summarise(rows: list[dict]) -> dict:
    groups: dict[str, list[dict]] = collections.defaultdict(list)
    for row in rows:
        if row.get("status") == "ok":
            scenario = row["scenario"] if row["suite"] != "near_limits" else "near_limits"
            groups[f"{row['variant']}/{scenario}"].append(row)
    table = {}
    for key, trials in sorted(groups.items()):
        retreats = [r for r in (retreat_m(Path(t["run_dir"])) for t in trials if t.get("run_dir")) if r is not None]
        table[key] = {"trials": len(trials), "success": sum(t["success"] for t in trials),
                      "exit_codes": dict(collections.Counter(str(t["exit_code"]) for t in trials)),
                      "median_time_to_converge_s": float(np.median([t["time_to_converge_s"] for t in trials
                                                                    if t["success"]]))
                      if any(t["success"] for t in trials) else None,
                      "blocked_ends": sum("blocked at step" in t["end_reason"] for t in trials),
                      "held_at_limit_before_the_end_s": sorted({float(m.group(1)) for t in trials
                                                                if (m := re.search(r"held there ([0-9.]+) s",
                                                                                   t["end_reason"]))}),
                      "max_retreat_m": retreats and {"median": float(np.median(retreats)),
                                                     "max": float(max(retreats))} or None}
    return table


if __name__ == "__main__":
    path = Path(sys.argv[1])
    rows = read_results(path)
    suite = rows[0]["suite"]
    write_results(suite, summarise(rows), note=" ".join(sys.argv[2:]) or None)
