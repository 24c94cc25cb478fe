"""Closed loop on the real pipeline: SAPIEN rendering, white-blob features, the paper's Kalman
filter and proportional law, lockstep schedule. Sized to keep CI short."""

import json

import pytest

from uvs_core.bench.suite import PROJECTED_WORLD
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


def test_lockstep_is_deterministic_on_the_default_probe_path(uvs_host, tmp_path):
    """The example as shipped (exploratory probes, stall re-probes on), with a seed: the same record twice."""
    def run(name):
        overrides = [f"record.dir={tmp_path}", f"record.name={name}", "record.progress=false", "record.plots=false",
                     "task.max_steps=40", "schedule.seed=7"]
        run_pipeline(load_pipeline("examples/four_dots.yaml", uvs_host, overrides))
        goal = json.loads((tmp_path / name / "goal.json").read_text())
        return goal, [json.loads(line) for line in (tmp_path / name / "steps.jsonl").read_text().splitlines()]

    (goal_a, first), (goal_b, second) = run("a"), run("b")
    assert len(goal_a["probes"]) == 6 and goal_a["probes"] == goal_b["probes"] and goal_a["J0"] == goal_b["J0"]
    assert len(first) == len(second) == 40
    for a, b in zip(first, second, strict=True):
        assert (a["t"], a["q"], a["f"], a["u"], a["J_hat"]) == (b["t"], b["q"], b["f"], b["u"], b["J_hat"])


def test_the_fast_example_converges_without_re_probing(uvs_host, tmp_path):
    """uvs's best uncalibrated pipeline on the paper's task: no stall re-probe, below 0.1 px true."""
    pipeline = load_pipeline("examples/four_dots_fast.yaml", uvs_host,
                             [f"record.dir={tmp_path}", "record.name=fast", "record.progress=false",
                              "record.plots=false"])
    result = run_pipeline(pipeline)
    summary = result.summary
    assert result.exit_code == 0, summary["end_reason"]
    assert summary["reprobes"] == [] and summary["final_true_error_px"] < 0.1
    # the paper's filter needs ~50 s here (with re-probes); the true Jacobian ~18 s (README)
    assert summary["time_to_converge_s"] < 25.0
    rows = [json.loads(line) for line in (tmp_path / "fast" / "steps.jsonl").read_text().splitlines()]
    errors = sorted(row["truth"]["J_hat_error"] for row in rows)
    assert errors[len(errors) // 2] < 0.15  # J_hat keeps up: median relative error along the path


def test_a_run_is_fixed_by_its_seed_including_dither_and_faults(uvs_host, tmp_path):
    """On the projection backend: the seed's draws (dither, feature outliers, the error model) come
    after the image; the render's own determinism is the test above's."""
    def run(name, seed):
        overrides = [f"record.dir={tmp_path}", f"record.name={name}", "record.progress=false", "record.plots=false",
                     "task.max_steps=40", f"schedule.seed={seed}", "faults.feature_outliers.rate=0.2",
                     *PROJECTED_WORLD]
        result = run_pipeline(load_pipeline("examples/four_dots_fast.yaml", uvs_host, overrides))
        rows = [json.loads(line) for line in (tmp_path / name / "steps.jsonl").read_text().splitlines()]
        return result.summary, rows

    (first, a), (second, b), (_, c) = run("a", 5), run("b", 5), run("c", 6)
    assert len(a) == len(b) == 40 and first["faults_injected"] == second["faults_injected"] > 0
    for x, y in zip(a, b, strict=True):
        assert (x["t"], x["q"], x["f"], x["u"], x["J_hat"]) == (y["t"], y["q"], y["f"], y["u"], y["J_hat"])
    assert any(x["u"] != z["u"] for x, z in zip(a, c, strict=False))  # another seed: another dither and other faults
