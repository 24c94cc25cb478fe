"""One suite trial run end to end on the projection backend (uvs_core/bench/trials.py run_trial):
which run directories are kept, the running marker gone afterwards, a trial that raises as a
failed row, an interrupt passed on; the trials a suite expands to, in order."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest
from checkout import ROOT

from uvs_core.bench import trials as trials_module
from uvs_core.bench.suite import load_suite
from uvs_core.bench.trials import expand, run_trial, running_marker

FAST = ROOT / "examples" / "four_dots_fast.yaml"


@pytest.fixture(scope="module")
def loaded(tmp_path_factory):
    from uvs_core.host import PluginHost
    path = tmp_path_factory.mktemp("suite") / "suite.yaml"
    path.write_text(f"""\
name: small
pipeline: {FAST}
world: projected
set: [task.max_steps=12]
trials: 2
first_seed: 4
variants:
  - name: fast
  - name: oracle
    set: ["estimator={{type: oracle}}"]
scenarios:
  - name: wide
    start: {{random: {{roll_deg: [-120, 120], tilt_deg: 20, lateral_m: 0.1, distance_m: [0.35, 1.0]}}}}
  - name: paper
    start: pipeline
    trials: 1
    variants: [fast]
""")
    return load_suite(path, PluginHost())


def test_a_suite_expands_scenario_by_scenario_and_seed_by_seed(loaded, tmp_path):
    found = expand(loaded, tmp_path)
    assert [t.key for t in found] == ["fast/wide/4", "oracle/wide/4", "fast/wide/5", "oracle/wide/5", "fast/paper/4"]
    assert found[0].random_start == {"roll_deg": [-120, 120], "tilt_deg": 20, "lateral_m": 0.1,
                                     "distance_m": [0.35, 1.0]}
    assert found[-1].random_start is None and all(t.runs_dir == str(tmp_path) for t in found)
    assert found[0].pipeline_text == FAST.read_text() and found[0].pipeline_name == str(FAST.resolve())
    assert found[0].spec != found[2].spec and found[0].code == found[2].code  # another seed, the same code
    assert found[0].keep_run == "failed" and found[0].suite == "small"


@pytest.mark.parametrize("keep, kept", [("none", False), ("failed", True), ("all", True)])
def test_which_run_directories_are_kept(loaded, tmp_path, keep, kept):
    trial = dataclasses.replace(expand(loaded, tmp_path)[0], keep_run=keep)
    row = run_trial(trial)
    run_dir = tmp_path / "fast" / "wide" / "seed0004"
    assert row["status"] == "ok" and not row["success"] and row["steps"] == 12  # 12 steps: not converged
    assert ("run_dir" in row) is kept and run_dir.exists() is kept
    if kept:
        assert row["run_dir"] == str(run_dir) and (run_dir / "steps.jsonl").exists()
    assert row["trial_wall_s"] > 0 and len(row["start_joints"]) == 6
    assert not running_marker(trial).exists() and running_marker(trial).parent.exists()
    assert row["key"] == "fast/wide/4" and row["seed"] == 4 and row["spec"] == trial.spec


def test_a_trial_from_the_pipelines_own_start_has_no_drawn_start(loaded, tmp_path):
    row = run_trial(dataclasses.replace(expand(loaded, tmp_path)[-1], keep_run="none"))
    assert row["status"] == "ok" and row["start_joints"] is None


def test_a_trial_that_raises_is_a_failed_row_and_an_interrupt_goes_on(loaded, tmp_path, monkeypatch):
    trial = dataclasses.replace(expand(loaded, tmp_path)[0], keep_run="all")

    def broken(trial, run_dir: Path):
        run_dir.mkdir(parents=True)
        raise RuntimeError("the stage broke")
    monkeypatch.setattr(trials_module, "_run", broken)
    row = run_trial(trial)
    assert row["status"] == "failed" and row["error"] == "RuntimeError: the stage broke"
    assert "Traceback" in row["traceback"] and "the stage broke" in row["traceback"]
    assert row["run_dir"] == str(tmp_path / "fast" / "wide" / "seed0004")  # kept: it failed
    assert not running_marker(trial).exists()

    def interrupted(trial, run_dir):
        assert running_marker(trial).exists()  # while it runs, the local engine can tell
        raise KeyboardInterrupt("SIGTERM")
    monkeypatch.setattr(trials_module, "_run", interrupted)
    with pytest.raises(KeyboardInterrupt):
        run_trial(trial)
    assert not running_marker(trial).exists()


def test_a_run_that_was_interrupted_is_not_a_result(loaded, tmp_path, monkeypatch):
    from uvs_core.errors import ExitCode

    class Interrupted:
        exit_code, summary = ExitCode.INTERRUPTED, {"end_reason": "interrupted by SIGINT"}
    monkeypatch.setattr("uvs_core.runtime.runner.run_pipeline", lambda pipeline, progress_stream=None: Interrupted())
    with pytest.raises(KeyboardInterrupt, match="interrupted by SIGINT"):
        run_trial(dataclasses.replace(expand(loaded, tmp_path)[-1], keep_run="none"))


def test_the_marker_names_the_trial():
    trial = trials_module.Trial("s", "v", "sc", 3, "p", "", (), None, "/runs", "none", "spec", "code")
    assert running_marker(trial) == Path("/runs/.running/v__sc__3")
    assert trial.head() == {"key": "v/sc/3", "spec": "spec", "code": "code", "suite": "s", "variant": "v",
                            "scenario": "sc", "seed": 3}
