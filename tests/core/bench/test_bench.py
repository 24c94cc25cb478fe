"""`uvs bench` and `uvs replay` with short tasks: suites checked against the real pipeline's
stages (SAPIEN), suites run and runs replayed on the projection backend (what they check is the
bench and the replay, not the renderer)."""

import json
import signal
import time

import numpy as np
import pytest
from checkout import ROOT
from cli import start_uvs, uvs

from uvs_core.bench.results import read_results
from uvs_core.bench.suite import PROJECTED_WORLD, load_suite
from uvs_core.config import load_pipeline
from uvs_core.errors import ConfigError
from uvs_core.replay import replay
from uvs_core.runtime.runner import run_pipeline

FAST = ROOT / "examples" / "four_dots_fast.yaml"


def suite_text(extra_variant: str = "", scenarios: str = "", world: str = "rendered") -> str:
    return f"""\
name: small
pipeline: {FAST}
set: [task.max_steps=15]
trials: 2
baseline: oracle
variants:
  - name: fast
  - name: oracle
    set: ["estimator={{type: oracle}}"]
{extra_variant}
scenarios:
  - name: wide
    start: {{random: {{roll_deg: [-120, 120], tilt_deg: 20, lateral_m: 0.1, distance_m: [0.35, 1.0]}}}}
{scenarios}
world: {world}
"""


class TestSuiteValidation:
    def test_unknown_key_names_its_line(self, uvs_host, tmp_path):
        path = tmp_path / "suite.yaml"
        path.write_text(suite_text().replace("trials: 2", "trails: 2"))
        with pytest.raises(ConfigError) as caught:
            load_suite(path, uvs_host)
        assert any(p.startswith(f"trails at {path}:4:1: unknown key") and "did you mean 'trials'" in p
                   for p in map(str, caught.value.problems)), caught.value.problems

    def test_a_bad_start_distribution_key_is_checked_against_the_arm(self, uvs_host, tmp_path):
        path = tmp_path / "suite.yaml"
        path.write_text(suite_text().replace("tilt_deg: 20", "tilt: 20"))
        with pytest.raises(ConfigError) as caught:
            load_suite(path, uvs_host)
        assert any(p.startswith("scenarios.0.start.random.tilt at") and ":13:" in p and "did you mean 'tilt_deg'" in p
                   for p in map(str, caught.value.problems)), caught.value.problems

    @pytest.mark.parametrize("distribution, reason", [
        ("distance_m: [0.1, 0.2]", "a dot's rim is less than margin_px inside the image"),  # too close to see it
        ("margin_px: 1000", "a dot's rim is less than margin_px inside the image")])
    def test_a_start_distribution_no_draw_passes_is_refused_at_its_line(self, uvs_host, tmp_path, distribution,
                                                                         reason):
        path = tmp_path / "suite.yaml"
        path.write_text(suite_text(scenarios=f"  - {{name: never, start: {{random: {{{distribution}}}}}}}"))
        with pytest.raises(ConfigError) as caught:
            load_suite(path, uvs_host)
        problems = [str(p) for p in caught.value.problems]
        assert len(problems) == 1, problems  # the variants share the world, camera and goal: one check
        assert problems[0].startswith(f"scenarios.1.start.random at {path}:14:") and reason in problems[0]
        assert "no acceptable start in 40 draws" in problems[0] and "sampled from seed 0" in problems[0]
        assert "the goal view's: 0.50 m" in problems[0]

    def test_uvs_bench_refuses_an_infeasible_start_before_any_trial(self, tmp_path):
        (tmp_path / "suite.yaml").write_text(suite_text(
            scenarios="  - {name: never, start: {random: {distance_m: [0.1, 0.2]}}}"))
        result = uvs("bench", "suite.yaml", cwd=tmp_path)
        assert result.returncode == 2 and "scenarios.1.start.random at suite.yaml:14:" in result.stderr, result.stderr
        assert "no acceptable start" in result.stderr and not (tmp_path / "bench-out").exists()

    def test_a_trial_that_raises_becomes_a_failed_row(self, uvs_host, tmp_path):
        from dataclasses import replace

        from uvs_core.bench.trials import expand, run_trial
        path = tmp_path / "suite.yaml"
        path.write_text(suite_text(world="projected"))  # the bench's failed row, not the renderer
        trial = replace(expand(load_suite(path, uvs_host), tmp_path / "runs")[0], random_start={"margin_px": 1000})
        row = run_trial(trial)
        assert row["status"] == "failed" and row["key"] == "fast/wide/0", row
        assert row["error"].startswith("NoAcceptableStart: random_start: no acceptable start in 1000 draws")
        assert "Traceback" in row["traceback"] and not (tmp_path / "runs" / "fast").exists()

    def test_a_variant_whose_pipeline_does_not_validate_is_named(self, uvs_host, tmp_path):
        path = tmp_path / "suite.yaml"
        path.write_text(suite_text("  - name: bad\n    set: [controller.gain=-1]"))
        with pytest.raises(ConfigError) as caught:
            load_suite(path, uvs_host)
        assert any("variants.2 (bad)" in p and "controller.gain" in p for p in map(str, caught.value.problems))

    def test_unknown_baseline_and_duplicate_names(self, uvs_host, tmp_path):
        path = tmp_path / "suite.yaml"
        path.write_text(suite_text("  - name: fast").replace("baseline: oracle", "baseline: nope"))
        with pytest.raises(ConfigError, match="name 'fast' is used twice"):
            load_suite(path, uvs_host)


@pytest.mark.slow
class TestRunningSuites:
    def test_local_engine_runs_resumes_and_reports(self, tmp_path):
        (tmp_path / "suite.yaml").write_text(suite_text(world="projected"))
        first = uvs("bench", "suite.yaml", "--jobs", "2", cwd=tmp_path)
        rows = read_results(tmp_path / "bench-out" / "small.jsonl")
        assert len(rows) == 4, first.stderr
        ok = [r for r in rows if r["scenario"] == "wide"]
        assert all(r["status"] == "ok" and r["steps"] == 15 for r in ok), ok
        # the same seed draws the same start for every variant (paired comparisons)
        by_seed = {}
        for r in ok:
            by_seed.setdefault(r["seed"], []).append(r["start_joints"])
        assert all(np.allclose(a, b) for a, b in by_seed.values()) and len(by_seed) == 2
        assert first.returncode == 0  # no failed trial (a failing one: test_a_trial_that_raises_becomes_a_failed_row)
        assert "### scenario `wide`" in first.stdout and "| oracle | 2 |" in first.stdout
        report = tmp_path / "bench-out" / "small-report"
        assert (report / "report.csv").exists() and (report / "wide.png").stat().st_size > 10_000

        again = uvs("bench", "suite.yaml", "--jobs", "2", cwd=tmp_path)
        assert "4 already in" in again.stderr and "0 to run" in again.stderr
        assert len(read_results(tmp_path / "bench-out" / "small.jsonl")) == 4

    @pytest.mark.wall_clock  # terminates the suite after its first result, against deadlines
    def test_a_terminated_suite_keeps_its_finished_trials_and_a_rerun_completes_it(self, tmp_path):
        (tmp_path / "suite.yaml").write_text(suite_text(world="projected").replace("trials: 2", "trials: 5"))
        results = tmp_path / "bench-out" / "small.jsonl"
        process = start_uvs("bench", "suite.yaml", "--jobs", "1", cwd=tmp_path)
        deadline = time.monotonic() + 240
        while len(read_results(results)) < 1 and time.monotonic() < deadline and process.poll() is None:
            time.sleep(0.2)
        process.send_signal(signal.SIGTERM)
        _, stderr = process.communicate(timeout=120)
        kept = read_results(results)
        assert process.returncode == 143 and "finished trials are in" in stderr, stderr[-2000:]
        assert 1 <= len(kept) < 10 and all(r["status"] == "ok" for r in kept)
        again = uvs("bench", "suite.yaml", "--jobs", "2", cwd=tmp_path)
        assert f"{len(kept)} already in" in again.stderr and again.returncode == 0, again.stderr[-2000:]
        assert sorted(r["key"] for r in read_results(results)) == sorted(
            f"{v}/wide/{s}" for v in ("fast", "oracle") for s in range(5))

    def test_ray_engine_runs_the_same_trials(self, tmp_path):
        pytest.importorskip("ray", reason="the `ray` extra is not installed (pip install -e '.[ray]' in the checkout)")
        (tmp_path / "suite.yaml").write_text(suite_text(world="projected"))
        result = uvs("bench", "suite.yaml", "--jobs", "2", "--engine", "ray", cwd=tmp_path)
        rows = read_results(tmp_path / "bench-out" / "small.jsonl")
        assert result.returncode == 0, result.stderr[-2000:]
        assert sorted(r["key"] for r in rows) == ["fast/wide/0", "fast/wide/1", "oracle/wide/0", "oracle/wide/1"]
        assert all(r["status"] == "ok" for r in rows) and "Ray start-up" in result.stderr


@pytest.mark.slow  # a whole run: kept out of the mutation runs' test selection (docs/testing.md)
def test_replay_of_a_recorded_run_reproduces_its_kalman_estimates(uvs_host, tmp_path):
    overrides = [f"record.dir={tmp_path}", "record.name=paper", "record.progress=false", "record.plots=false",
                 "task.max_steps=60", *PROJECTED_WORLD]
    run_pipeline(load_pipeline(ROOT / "examples" / "four_dots.yaml", uvs_host, overrides))
    result = replay(tmp_path / "paper", uvs_host)
    assert result.estimator == "kalman" and result.increments >= 25
    assert max(s["max_abs_diff"] for s in result.steps) <= 1e-9
    other = replay(tmp_path / "paper", uvs_host, "rls", ["estimator.forgetting=0.9"])
    assert max(s["max_abs_diff"] for s in other.steps) > 1e-3  # another estimator, another estimate
    assert all(s["error_replayed"] is not None for s in other.steps)
    with pytest.raises(ConfigError, match="estimator options"):
        replay(tmp_path / "paper", uvs_host, "rls", ["controller.gain=1"])
    summary = json.loads((tmp_path / "paper" / "summary.json").read_text())
    assert summary["steps"] == 60


def test_safety_metrics_measure_each_excess_against_the_runs_own_limits():
    from uvs_core.bench.trials import safety_metrics
    limits = {"velocity_rad_s": [1.0, 1.0], "position_rad": [[-1.0, 1.0], [None, None]], "position_margin_rad": 0.0,
              "max_acceleration_rad_s2": 10.0, "control_period_s": 0.02}  # 0.2 rad/s per step
    rows = [{"step": 1, "u": [0.0, 0.0], "q": [0.0, 5.0], "zero_reason": None},
            {"step": 2, "u": [0.2, 0.0], "q": [0.5, 50.0], "zero_reason": None},
            {"step": 3, "u": [0.0, 0.0], "q": [1.1, 0.0], "zero_reason": "features lost"},  # a stop: not ramped
            {"step": 4, "u": [0.5, 1.25], "q": [0.9, 0.0], "zero_reason": None}]
    summary = {"exit_code": 1, "steps": 5, "safety_limits": limits, "reprobes": [], "stop_failures": []}
    found = safety_metrics(summary, rows)
    assert found["ended_clean"] and found["record_lines_lost"] == 1
    assert found["velocity_excess"] == pytest.approx(0.25)
    assert found["position_excess"] == pytest.approx(0.1)  # joint 2 has no limits
    assert found["acceleration_excess"] == pytest.approx(1.25 - 0.2)
    crashed = safety_metrics({**summary, "exit_code": 4}, rows)
    assert not crashed["ended_clean"]
    assert not safety_metrics({**summary, "stop_failures": ["serial timeout"]}, rows)["ended_clean"]


@pytest.mark.parametrize("args, message", [
    (("bench", "report"), "error: uvs bench report: give the results file, e.g. uvs bench report "
                          "bench-out/wide.jsonl"),
    (("bench", "suite.yaml", "out.jsonl"), "error: uvs bench: unexpected argument out.jsonl; did you mean "
                                           "`uvs bench report out.jsonl`?"),
    (("bench", "suite.yaml", "--jobs", "0"), "error: --jobs must be at least 1, got 0"),
])
def test_a_mistake_on_the_bench_command_line_says_what_to_type_and_exits_2(tmp_path, args, message):
    result = uvs(*args, cwd=tmp_path)
    assert result.returncode == 2 and result.stderr.strip() == message, result.stderr
