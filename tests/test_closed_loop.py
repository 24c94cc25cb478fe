"""Closed loop on the real pipeline: SAPIEN rendering, white-blob features, the paper's Kalman
filter and proportional law, lockstep schedule. Sized to keep CI short."""

import json

import pytest

from uvs_core.config import load_pipeline
from uvs_core.runtime.runner import run_pipeline

pytestmark = [pytest.mark.sim, pytest.mark.slow]


def test_paper_scenario_converges_below_a_tenth_of_a_pixel(uvs_host, tmp_path):
    pipeline = load_pipeline("examples/four_dots.yaml", uvs_host,
                             [f"record.dir={tmp_path}", "record.name=paper", "record.progress=false"])
    result = run_pipeline(pipeline)
    summary = result.summary
    assert result.exit_code == 0, summary["end_reason"]
    assert summary["converged"]
    assert summary["final_error_px"] < 0.1
    assert summary["final_true_error_px"] < 0.1
    assert summary["peak_joint_velocity_rad_s"] <= 3.15 + 1e-9
    on_disk = json.loads((tmp_path / "paper" / "summary.json").read_text())
    assert on_disk["steps"] == summary["steps"]
    assert (tmp_path / "paper" / "fig5.png").stat().st_size > 10_000


def test_lockstep_is_deterministic(uvs_host, tmp_path):
    def run(name):
        overrides = [f"record.dir={tmp_path}", f"record.name={name}", "record.progress=false", "record.plots=false",
                     "estimator.init=identity", "task.max_steps=30", "schedule.reprobe_on_stall=false"]
        run_pipeline(load_pipeline("examples/four_dots.yaml", uvs_host, overrides))
        return [json.loads(line) for line in (tmp_path / name / "steps.jsonl").read_text().splitlines()]

    first, second = run("a"), run("b")
    assert len(first) == len(second) == 30
    for a, b in zip(first, second):
        assert (a["t"], a["q"], a["f"], a["u"], a["J_hat"]) == (b["t"], b["q"], b["f"], b["u"], b["J_hat"])
