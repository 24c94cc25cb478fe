"""A trial whose run directory nobody keeps records its rows in memory (record.rows: memory):
the same metrics as from steps.jsonl, without the file."""

from pathlib import Path

import pytest
from checkout import ROOT

from uvs_core.bench.suite import load_suite
from uvs_core.bench.trials import expand, run_trial
from uvs_core.runtime.recorder import to_jsonable

SUITE = f"""\
name: rows
pipeline: {ROOT / "examples" / "four_dots_fast.yaml"}
world: projected
set: [task.max_steps=120]
trials: 1
keep_runs: KEEP
variants: [{{name: fast}}]
scenarios:
  - name: wide
    start: {{random: {{roll_deg: [-120, 120], tilt_deg: 20, lateral_m: 0.1, distance_m: [0.35, 1.0]}}}}
"""

VOLATILE = ("trial_wall_s", "wall_time_s", "compute_ms", "run_dir", "spec", "key")


def one_trial(uvs_host, tmp_path: Path, keep: str) -> tuple[dict, Path]:
    path = tmp_path / f"{keep}.yaml"
    path.write_text(SUITE.replace("KEEP", keep))
    runs = tmp_path / f"runs-{keep}"
    (trial,) = expand(load_suite(path, uvs_host), runs)
    return run_trial(trial), runs


@pytest.mark.slow
def test_rows_kept_in_memory_give_the_metrics_the_file_gives(uvs_host, tmp_path):
    in_memory, _ = one_trial(uvs_host, tmp_path, "none")
    from_file, runs = one_trial(uvs_host, tmp_path, "all")
    assert in_memory["status"] == from_file["status"] == "ok", (in_memory.get("error"), from_file.get("error"))
    assert (Path(from_file["run_dir"]) / "steps.jsonl").stat().st_size > 0
    assert in_memory["steps"] == 120 and in_memory["J_hat_error_path"] is not None
    same = {key: value for key, value in from_file.items() if key not in VOLATILE}
    assert to_jsonable({key: in_memory[key] for key in same}) == to_jsonable(same)
