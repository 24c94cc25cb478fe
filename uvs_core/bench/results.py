"""The results file: one JSON object per finished trial (JSON lines), appended and flushed as
each trial finishes, so an interrupted suite keeps every finished trial and a rerun skips them.

Row keys: key ("variant/scenario/seed"), spec (digest of the trial's inputs and code), code
(digest of the code that ran it), baseline (the suite's baseline variant), suite, variant,
scenario, seed, status ("ok" or "failed": the trial raised, with error and traceback), and for
"ok" rows: converged, success (converged and true final error below the task tolerance),
exit_code, end_reason, steps, time_to_converge_s (from the first exploratory move at the start
to convergence), sim_time_s, goal_probe_time_s, final_error_px, final_true_error_px, reprobes,
faults_injected, J_hat_error_median / _max / _path (||J_hat - J||_F / ||J||_F over the run, and
at 21 evenly spaced fractions of its steps), compute_ms (estimator + controller per control
step), wall_time_s, feature_excursion_px, camera_translation_excursion_m,
camera_rotation_excursion_deg, joint_limit_margin_rad (excursion.py), start_joints;
trial_wall_s always; run_dir when the run was kept.
"""

from __future__ import annotations

import json
from pathlib import Path

from ..runtime.recorder import to_jsonable


def read_results(path: Path) -> list[dict]:
    """Every row; a last line cut short (the process was killed mid-write) is ignored."""
    path = Path(path)
    if not path.exists():
        return []
    rows = []
    for line in path.read_text().splitlines():
        try:
            rows.append(json.loads(line))
        except json.JSONDecodeError:
            continue
    return rows


def latest_by_key(rows: list[dict]) -> dict[str, dict]:
    """The last row of each trial key (a rerun's row supersedes an earlier one)."""
    return {row["key"]: row for row in rows if "key" in row}


class ResultsFile:
    def __init__(self, path: Path):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        if self.path.exists() and self.path.stat().st_size:
            with open(self.path, "rb+") as existing:
                existing.seek(-1, 2)
                if existing.read(1) != b"\n":  # a line cut short by a kill: end it, so it stays one bad line
                    existing.write(b"\n")

    def append(self, row: dict) -> None:
        with open(self.path, "a") as out:
            out.write(json.dumps(to_jsonable(row)) + "\n")
            out.flush()
