"""Details of a suite's trials (uvs_core/bench/trials.py) the other trial tests leave open: the code
digest and spec each trial carries, what the digest covers, one plugin host per worker, and of a
trial run on the projection backend (test_run_trial.py's suite): the start drawn from its seed, a
stale run directory replaced, rows kept in memory when no one keeps the directory, the goal read
for the excursions, a run without a goal, success against the pipeline's tolerance and the safety
excesses from the commands the arm received; of run_trial: the traceback's length, the wall time
and a successful trial's directory dropped; of safety_metrics: three more limits by hand."""

from __future__ import annotations

import dataclasses
import json
import sys
import time
import types
from pathlib import Path

import pytest
import test_run_trial
from test_trial_metrics import LIMITS, step

from uvs_core.bench import trials as trials_module
from uvs_core.bench.excursion import excursion_metrics
from uvs_core.bench.trials import Trial, code_digest, expand, run_trial, safety_metrics, trial_spec
from uvs_core.errors import DeviceError, ExitCode
from uvs_core.host import PluginHost
from uvs_core.runtime import runner
from uvs_core.runtime.recorder import read_steps

loaded = test_run_trial.loaded  # that module's suite fixture, found by name

# --- what each trial carries -------------------------------------------------------------------------


def test_every_trial_carries_its_code_digest_and_a_spec_of_all_it_depends_on(loaded, tmp_path):
    """code: the digest of its pair's stage classes; spec: of its text, overrides, random start,
    seed and that code (a stored row with another spec is run again)."""
    found = expand(loaded, tmp_path)
    assert any(t.random_start is not None for t in found)
    for t in found:
        assert t.code == code_digest(loaded.pipelines[(t.variant, t.scenario)].stage_classes.values())
        assert t.spec == trial_spec(t.pipeline_text, t.overrides, t.random_start, t.seed, t.code)


def test_a_spec_does_not_depend_on_the_key_order_of_the_random_start():
    """The random block in another key order is the same start: stored results stay fresh."""
    assert trial_spec("text", ("a=1",), {"roll_deg": [-5, 5], "tilt_deg": 20}, 3, "code") == \
        trial_spec("text", ("a=1",), {"tilt_deg": 20, "roll_deg": [-5, 5]}, 3, "code")


# --- what the code digest covers ----------------------------------------------------------------------


def fake_module(monkeypatch, name: str, file: Path) -> None:
    """An imported module `name` whose source is `file` (for the time of the test); a package
    (an __init__.py) has its folder as its path, as the import system gives it."""
    module = types.ModuleType(name)
    module.__file__ = str(file)
    if file.name == "__init__.py":
        module.__path__ = [str(file.parent)]
    monkeypatch.setitem(sys.modules, name, module)


def stage_class(module: str) -> type:
    return type("Stage", (), {"__module__": module})


def test_the_digest_covers_every_python_file_of_a_stages_plugin_package(tmp_path, monkeypatch):
    """A 12-hex-digit digest that changes with any .py file of the package a stage's module is in,
    subpackages too."""
    package = tmp_path / "acme_stages"
    (package / "tools").mkdir(parents=True)
    for path in (package / "__init__.py", package / "stages.py", package / "tools" / "util.py"):
        path.write_text("# one\n")
    fake_module(monkeypatch, "acme_stages", package / "__init__.py")
    fake_module(monkeypatch, "acme_stages.stages", package / "stages.py")
    cls = stage_class("acme_stages.stages")
    before = code_digest([cls])
    assert len(before) == 12 and int(before, 16) >= 0
    (package / "tools" / "util.py").write_text("# two\n")
    assert code_digest([cls]) != before


def test_the_digest_of_a_single_module_plugin_covers_that_file_only(tmp_path, monkeypatch):
    """Other .py files next to a top-level module (site-packages) are not its plugin's code."""
    module = tmp_path / "acme_single.py"
    module.write_text("# one\n")
    (tmp_path / "unrelated.py").write_text("# one\n")
    fake_module(monkeypatch, "acme_single", module)
    cls = stage_class("acme_single")
    before = code_digest([cls])
    (tmp_path / "unrelated.py").write_text("# two\n")
    assert code_digest([cls]) == before
    module.write_text("# two\n")
    assert code_digest([cls]) != before


def test_a_worker_makes_its_plugin_host_once(monkeypatch):
    """The first trial of a worker process makes the host; the later ones reuse it."""
    monkeypatch.setattr(trials_module, "_HOST", None)
    first = trials_module._host()
    assert isinstance(first, PluginHost) and trials_module._host() is first


# --- a trial run on the projection backend -----------------------------------------------------------


def run_recorded(monkeypatch, after=lambda result: None) -> list:
    """run_pipeline as it is, `after(result)` called on each result; the results, in order."""
    real, results = runner.run_pipeline, []

    def recorded(pipeline, progress_stream=None):
        result = real(pipeline, progress_stream=progress_stream)
        after(result)
        results.append(result)
        return result
    monkeypatch.setattr(runner, "run_pipeline", recorded)
    return results


def test_a_trial_draws_the_same_start_from_its_seed_every_time(loaded, tmp_path):
    """The start is drawn from the trial's seed: a rerun starts where the first run did."""
    first, _, other_seed = expand(loaded, tmp_path)[:3]  # fast/wide/4, oracle/wide/4, fast/wide/5
    rows = [run_trial(dataclasses.replace(trial, keep_run="none")) for trial in (first, first, other_seed)]
    assert all(row["status"] == "ok" for row in rows)
    starts = [row["start_joints"].tolist() for row in rows]
    assert starts[0] == starts[1] != starts[2]


def test_a_pipeline_a_trial_cannot_load_is_a_failed_row_naming_its_file_and_line(loaded, tmp_path):
    """The pipeline's text is checked under its own file's name."""
    trial = expand(loaded, tmp_path)[-1]  # fast/paper/4
    bad = dataclasses.replace(trial, pipeline_text=trial.pipeline_text + "bogus: 1\n", keep_run="none")
    row = run_trial(bad)
    line = bad.pipeline_text.count("\n")
    assert row["status"] == "failed"
    assert row["error"].startswith(f"ConfigError: bogus at {trial.pipeline_name}:{line}:1: ")


def test_a_partial_run_directory_left_by_an_interrupted_trial_is_replaced(loaded, tmp_path):
    """The rerun records into the trial's own directory, not next to the stale one."""
    trial = dataclasses.replace(expand(loaded, tmp_path)[-1], keep_run="all")
    run_dir = tmp_path / "fast" / "paper" / "seed0004"
    run_dir.mkdir(parents=True)
    (run_dir / "steps.jsonl").write_text('{"step": 1, "partial')
    row = run_trial(trial)
    assert row["status"] == "ok" and row["run_dir"] == str(run_dir)
    assert [p.name for p in run_dir.parent.iterdir()] == ["seed0004"]
    assert len(read_steps(run_dir)) == row["steps"] == 12


def test_a_trial_whose_run_directory_nobody_keeps_writes_no_steps(loaded, tmp_path, monkeypatch):
    """keep_run none: the rows stay in memory (no steps.jsonl, no commands.jsonl); the row is the same."""
    results = run_recorded(monkeypatch)
    row = run_trial(dataclasses.replace(expand(loaded, tmp_path)[-1], keep_run="none"))
    assert row["status"] == "ok" and row["steps"] == 12
    result, = results
    assert result.steps is not None and len(result.steps) == 12
    assert not (Path(result.run_dir) / "steps.jsonl").exists()
    assert not (Path(result.run_dir) / "commands.jsonl").exists()


def test_the_excursions_of_a_row_are_measured_against_the_recorded_goal(loaded, tmp_path):
    """goal.json's goal: the feature and camera excursions are numbers, those of the run's record."""
    row = run_trial(dataclasses.replace(expand(loaded, tmp_path)[0], keep_run="all"))
    run_dir = Path(row["run_dir"])
    expected = excursion_metrics(read_steps(run_dir), json.loads((run_dir / "goal.json").read_text()),
                                 json.loads((run_dir / "summary.json").read_text()))
    assert row["feature_excursion_px"] is not None and row["camera_translation_excursion_m"] is not None
    assert {key: row[key] for key in expected} == expected


def test_a_run_that_fails_before_teaching_its_goal_is_a_row_with_its_exit_code(loaded, tmp_path, monkeypatch):
    """No goal.json: the trial's row says how the run ended, with no excursion to measure."""
    from uvs_core.runtime import servo_run

    def no_frame(*args, **kwargs):
        raise DeviceError("camera: no frame")
    monkeypatch.setattr(servo_run, "teach_goal", no_frame)
    row = run_trial(dataclasses.replace(expand(loaded, tmp_path)[-1], keep_run="all"))
    assert row["status"] == "ok" and row["exit_code"] == ExitCode.STAGE_FAILED
    assert row["end_reason"] == "camera: no frame" and not row["success"] and not row["ended_clean"]
    assert row["feature_excursion_px"] is None
    assert not (Path(row["run_dir"]) / "goal.json").exists()


def test_a_trial_that_converges_within_the_pipelines_tolerance_succeeds(loaded, tmp_path):
    """From the goal pose itself: converged at once, true error 0 px < task.tolerance_px."""
    trial = expand(loaded, tmp_path)[-1]
    goal = loaded.pipelines[("fast", "paper")].config.task.desired.from_joints
    at_goal = dataclasses.replace(trial, keep_run="none",
                                  overrides=(*trial.overrides, "task.hold_steps=1", f"task.start.joints={list(goal)}"))
    row = run_trial(at_goal)
    assert row["status"] == "ok" and row["converged"] and row["success"]
    assert row["final_true_error_px"] < loaded.pipelines[("fast", "paper")].config.task.tolerance_px


def test_a_command_over_the_limits_counts_though_no_recorded_step_shows_it(loaded, tmp_path, monkeypatch):
    """The excesses come from every command the arm received: one past the speed limit, after the
    run's last (zero) command, is 1 rad/s over and a jump of limit + 1 rad/s in one period."""
    def one_more_command(result):
        speed = result.summary["safety_limits"]["velocity_rad_s"][0]
        result.commands.append({"t": None, "u": [speed + 1.0, 0.0, 0.0, 0.0, 0.0, 0.0], "cause": "control"})
    results = run_recorded(monkeypatch, one_more_command)
    row = run_trial(dataclasses.replace(expand(loaded, tmp_path)[-1], keep_run="none"))
    limits = results[0].summary["safety_limits"]
    assert results[0].commands[-2]["u"].tolist() == [0.0] * 6
    assert row["velocity_excess"] == pytest.approx(1.0)
    assert row["acceleration_excess"] == pytest.approx(limits["velocity_rad_s"][0] + 1.0
                                                       - limits["max_acceleration_rad_s2"] * limits["control_period_s"])


# --- run_trial around the run (the run replaced) ------------------------------------------------------


def a_trial(tmp_path, keep_run: str = "failed") -> Trial:
    return Trial("s", "v", "sc", 3, "p", "", (), None, str(tmp_path), keep_run, "spec", "code")


def test_a_failed_rows_traceback_keeps_its_first_eight_frames(tmp_path, monkeypatch):
    """Rows stay small: a deep failure's traceback is cut at 8 frames, the error still last."""
    def deep(trial, run_dir, depth=20):  # deep and deeper alternate: no frame repeats the one before
        if depth:
            return deeper(trial, run_dir, depth - 1)
        raise RuntimeError("deep down")

    def deeper(trial, run_dir, depth):
        return deep(trial, run_dir, depth)
    monkeypatch.setattr(trials_module, "_run", deep)
    row = run_trial(a_trial(tmp_path))
    assert row["status"] == "failed" and row["traceback"].endswith("RuntimeError: deep down\n")
    assert sum(line.startswith('  File "') for line in row["traceback"].splitlines()) == 8


def test_a_trials_wall_time_is_how_long_it_took(tmp_path, monkeypatch):
    """trial_wall_s: the seconds run_trial took, the run's included."""
    def slow(trial, run_dir):
        time.sleep(0.05)
        return {"success": True}
    monkeypatch.setattr(trials_module, "_run", slow)
    started = time.perf_counter()
    row = run_trial(a_trial(tmp_path))
    assert 0.05 <= row["trial_wall_s"] <= time.perf_counter() - started


@pytest.mark.parametrize("success, kept", [(True, False), (False, True)])
def test_keep_failed_keeps_only_the_directories_of_trials_that_did_not_succeed(tmp_path, monkeypatch, success, kept):
    """keep_runs: failed (the default): a trial that succeeded leaves no run directory behind."""
    def recorded(trial, run_dir):
        run_dir.mkdir(parents=True)
        (run_dir / "steps.jsonl").touch()
        return {"success": success}
    monkeypatch.setattr(trials_module, "_run", recorded)
    row = run_trial(a_trial(tmp_path, "failed"))
    run_dir = tmp_path / "v" / "sc" / "seed0003"
    assert row["status"] == "ok" and run_dir.exists() is kept and ("run_dir" in row) is kept


# --- safety_metrics by hand (test_trial_metrics.py's limits: 0.2 rad/s a step) -----------------------


def test_a_jump_into_the_second_command_counts():
    """The change into the second command (index 1) is ramped: 0.9 rad/s in a step is 0.7 over."""
    commands = [{"u": [0.0, 0.0], "cause": "control"}, {"u": [0.9, 0.0], "cause": "control"}]
    out = safety_metrics({"exit_code": 0, "steps": 1, "safety_limits": LIMITS}, [step(1, [0.9, 0.0], [0.0, 0.0])],
                         commands)
    assert out["acceleration_excess"] == pytest.approx(0.7)


def test_without_commands_a_record_whose_later_steps_are_all_stops_has_no_acceleration_excess():
    """Stops are not ramped: with nothing ramped, the excess is 0 (not missing)."""
    rows = [step(1, [0.5, 0.0], [0.0, 0.0]), step(2, [0.0, 0.0], [0.0, 0.0], "features lost")]
    assert safety_metrics({"exit_code": 1, "steps": 2, "safety_limits": LIMITS}, rows)["acceleration_excess"] == 0.0


def test_a_joint_below_its_lower_limit_is_a_position_excess():
    """Below the lower bound counts as much as above the upper one."""
    rows = [step(1, [0.0, 0.0], [-1.5, 0.0])]  # joint 1: 0.5 below -1.0
    out = safety_metrics({"exit_code": 0, "steps": 1, "safety_limits": LIMITS}, rows)
    assert out["position_excess"] == pytest.approx(0.5)
