"""`uvs tune`: a small study on the projection backend runs, resumes from its SQLite storage and
writes a pipeline that validates; bad tune files exit 2 naming file:line."""

import json
import signal
import sqlite3
import time
from pathlib import Path

import pytest
from checkout import ROOT
from cli import start_uvs, uvs

from uvs_core.config import load_pipeline
from uvs_core.tune.space import yaml_value
from uvs_core.tune.spec import Objective
from uvs_core.tune.study import score

pytest.importorskip("optuna")

SUITE = f"""\
name: tiny
pipeline: {ROOT / "examples" / "four_dots_fast.yaml"}
world: projected
set: [task.max_steps=60]
trials: 1
keep_runs: none
variants: [{{name: fast}}]
scenarios:
  - name: wide
    start: {{random: {{roll_deg: [-120, 120], tilt_deg: 20, lateral_m: 0.1, distance_m: [0.35, 1.0]}}}}
"""

TUNE = """\
name: tiny
suite: suite.yaml
trials: 5
space:
  controller.gain: [0.2, 2.0]
  estimator.state_noise_per_rad: {log: [10, 1.0e4]}
  excitation.amplitude: [0.0, 1.0]
objective: {success_at_least: 0.5}
"""


def trial_count(db) -> int:
    with sqlite3.connect(db) as connection:
        return connection.execute("SELECT COUNT(*) FROM trials WHERE state = 'COMPLETE'").fetchone()[0]


def trials_so_far(db) -> int:
    """trial_count while the study may still be creating its storage: 0 until the file and its
    tables are there (Optuna creates the file first)."""
    try:
        return trial_count(db) if db.exists() else 0
    except sqlite3.OperationalError:
        return 0


@pytest.mark.slow
def test_a_five_trial_study_runs_resumes_and_writes_a_pipeline_that_validates(uvs_host, tmp_path):
    (tmp_path / "suite.yaml").write_text(SUITE)
    (tmp_path / "tune.yaml").write_text(TUNE)
    out = tmp_path / "out"
    first = uvs("tune", str(tmp_path / "tune.yaml"), "--jobs", "1", "--out", str(out), cwd=tmp_path)
    assert first.returncode == 0, first.stderr
    assert trial_count(out / "tiny.db") == 5
    assert "trial 0:" in first.stderr and "trial 4:" in first.stderr
    again = uvs("tune", str(tmp_path / "tune.yaml"), "--jobs", "1", "--trials", "7", "--out", str(out), cwd=tmp_path)
    assert again.returncode == 0, again.stderr
    assert "5 of 7 trials" in again.stderr and "trial 4:" not in again.stderr and "trial 6:" in again.stderr
    assert trial_count(out / "tiny.db") == 7
    best = out / "tiny-best.yaml"
    pipeline = load_pipeline(best, uvs_host)  # a ready pipeline: the SAPIEN world of the suite's pipeline
    assert pipeline.stage_classes["arm"].name == "sapien_arm"
    tuned = {line.split("=")[0].strip("# "): float(line.split("=")[1]) for line in best.read_text().splitlines()
             if line.startswith("#   ")}
    assert tuned.keys() == {"controller.gain", "estimator.state_noise_per_rad", "excitation.amplitude"}
    assert pipeline.stage_configs["controller"].model_dump()["gain"] == tuned["controller.gain"]
    assert pipeline.config.excitation.amplitude == tuned["excitation.amplitude"]


@pytest.mark.parametrize("space, message", [
    ("  controller.gian: [0.2, 2.0]", "space.controller.gian at tune.yaml:6:3: the pipeline refuses "
                                      "controller.gian=0.2: unknown key"),
    ("  controller.gain: [2.0, 2.0]", "space.controller.gain at tune.yaml:6:3: range: the range [2.0, 2.0] is empty"),
    ("  controller.gain: {log: [-1, 2.0]}", "space.controller.gain at tune.yaml:6:3: log range: both bounds must "
                                            "be > 0"),
    ("  controller.gain: [0.2]", "space.controller.gain at tune.yaml:6:3: range: give [low, high], got 1 values"),
    ("  controller.gain: {int: [3, 1]}", "space.controller.gain at tune.yaml:6:3: int range: the range [3, 1] "
                                         "is empty"),
])
def test_a_bad_space_exits_2_naming_its_line(tmp_path, space, message):
    (tmp_path / "suite.yaml").write_text(SUITE)
    text = TUNE.replace("  controller.gain: [0.2, 2.0]\n  estimator.state_noise_per_rad: {log: [10, 1.0e4]}\n"
                        "  excitation.amplitude: [0.0, 1.0]", space)
    (tmp_path / "tune.yaml").write_text("# a tune file\n" + text)
    result = uvs("tune", "tune.yaml", "--jobs", "1", "--out", str(tmp_path / "out"), cwd=tmp_path)
    assert result.returncode == 2, result.stderr
    assert message in result.stderr, result.stderr


def test_an_unknown_tune_key_exits_2_naming_its_line(tmp_path):
    (tmp_path / "tune.yaml").write_text(TUNE + "trails: 3\n")
    result = uvs("tune", "tune.yaml", cwd=tmp_path)
    assert result.returncode == 2
    assert "trails at tune.yaml:9:1: unknown key; did you mean 'trials'?" in result.stderr, result.stderr


def test_the_score_ranks_every_set_that_reaches_the_success_rate_above_any_that_does_not():
    def rows(times):
        return [{"key": f"k{i}", "success": t is not None, "time_to_converge_s": t} for i, t in enumerate(times)]
    objective = Objective(success_at_least=0.75)
    fast_but_failing, _ = score(rows([1.0, 1.0, None, None]), objective, failure_time_s=50.0)
    slow_but_sure, info = score(rows([40.0, 45.0, 48.0, None]), objective, failure_time_s=50.0)
    assert slow_but_sure == 46.5 and info["success_rate"] == 0.75 and info["failed"] == ["k3"]
    assert fast_but_failing > 50.0 > slow_but_sure


def test_values_reach_the_pipeline_as_numbers():
    assert [yaml_value(v) for v in (1e-05, 2.0, 1e20, 3, True, "blend")] == ["1.0e-05", "2.0", "1.0e+20", "3",
                                                                             "true", "blend"]
    assert json.loads("[" + ",".join(yaml_value(v) for v in (1e-05, 1e20)) + "]") == [1e-05, 1e20]


@pytest.mark.parametrize("name, suite_trials", [("robust_kalman", 32), ("robust_kalman_wider", 64)])
def test_the_shipped_tune_files_validate_every_key_of_their_space_at_both_bounds(uvs_host, tmp_path, name,
                                                                                 suite_trials):
    from uvs_core.tune.spec import load_tune
    from uvs_core.tune.study import Study
    tune = load_tune(ROOT / "examples" / "tune" / f"{name}.yaml")
    study = Study(tune, uvs_host, tmp_path)  # validates the pipeline with each key at each bound
    assert len(study.trials) == suite_trials and study.variant.name == "fast"
    assert "controller.adaptive_gain.gain_at_zero" in tune.spec.space
    assert tune.spec.confirm is not None and tune.spec.confirm.world == "rendered"


def confirm_tiny(tmp_path, suite: str):
    """A one-trial study of `suite` and its confirmation on two projected held-out seeds: (the
    command's result, the confirmation file's contents)."""
    (tmp_path / "suite.yaml").write_text(suite)
    (tmp_path / "tune.yaml").write_text(TUNE.replace("trials: 5", "trials: 1")
                                        + "confirm: {world: projected, first_seed: 100, trials: 2}\n")
    out = tmp_path / "out"
    result = uvs("tune", str(tmp_path / "tune.yaml"), "--jobs", "1", "--out", str(out), cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    return result, json.loads((out / "tiny-confirm.json").read_text())


def test_the_held_out_confirmation_reports_each_trial_as_it_finishes_and_writes_both_pipelines(tmp_path):
    result, confirmed = confirm_tiny(tmp_path, SUITE)
    for name in ("default", "tuned"):  # each pipeline's trials, with uvs bench's progress line
        section = result.stderr.split(f"held-out projected seeds, the {name} pipeline: 2 trials")[1]
        assert "[1/2] failed 0  last fast/wide/100" in section and "[2/2] failed 0  last fast/wide/101" in section
    assert confirmed["seeds"] == [100, 101] and confirmed["default"]["trials"] == confirmed["tuned"]["trials"] == 2
    assert "scenarios" not in confirmed["tuned"]  # one start distribution: its numbers are the whole's


def test_a_confirmation_over_several_start_distributions_scores_each_beside_the_whole(tmp_path):
    near = ("  - name: near\n"  # a start a few degrees from the goal, given the steps to converge
            "    start: {random: {roll_deg: [-2, 2], tilt_deg: 1, lateral_m: 0.005, distance_m: [0.55, 0.56]}}\n"
            "    set: [task.max_steps=1500]\n")
    _, confirmed = confirm_tiny(tmp_path, SUITE + near)
    for name in ("default", "tuned"):
        whole, parts = confirmed[name], confirmed[name]["scenarios"]
        assert list(parts) == ["wide", "near"] and [part["trials"] for part in parts.values()] == [2, 2]
        assert whole["trials"] == 4
        assert sorted(whole["failed"]) == sorted(parts["wide"]["failed"] + parts["near"]["failed"])
        assert all(key.split("/")[1] == scenario for scenario, part in parts.items() for key in part["failed"])
        assert whole["success_rate"] == (parts["wide"]["success_rate"] + parts["near"]["success_rate"]) / 2


def _children(pid: int) -> set[int]:
    """The pids whose parent is `pid` (Linux /proc)."""
    found = set()
    for status in Path("/proc").glob("[0-9]*/status"):
        try:
            fields = dict(line.split(":\t", 1) for line in status.read_text().splitlines() if ":\t" in line)
        except OSError:
            continue
        if fields.get("PPid", "").strip() == str(pid):
            found.add(int(status.parent.name))
    return found


@pytest.mark.slow  # worker processes start and a study runs until it is killed
@pytest.mark.wall_clock  # waits for the workers against deadlines
def test_a_killed_study_stops_its_workers_and_keeps_its_finished_trials(tmp_path):
    (tmp_path / "suite.yaml").write_text(SUITE.replace("trials: 1", "trials: 4"))
    (tmp_path / "tune.yaml").write_text(TUNE.replace("trials: 5", "trials: 50"))
    out = tmp_path / "out"
    process = start_uvs("tune", str(tmp_path / "tune.yaml"), "--jobs", "2", "--out", str(out), cwd=tmp_path)
    deadline, workers = time.monotonic() + 240, set()
    # a finished trial in the storage, and the workers of the next parameter set running (each set
    # starts a pool of its own: between two sets there are none)
    while time.monotonic() < deadline:
        if trials_so_far(out / "tiny.db") >= 1:
            workers = _children(process.pid)
            if workers:
                break
        time.sleep(0.05)
    process.send_signal(signal.SIGTERM)  # to the study alone, not to its process group
    _, stderr = process.communicate(timeout=120)
    assert process.returncode == 143 and "finished trials are in" in stderr, stderr[-2000:]
    assert workers and trial_count(out / "tiny.db") >= 1
    deadline = time.monotonic() + 30
    while any(Path(f"/proc/{pid}").exists() for pid in workers) and time.monotonic() < deadline:
        time.sleep(0.2)
    assert not any(Path(f"/proc/{pid}").exists() for pid in workers), "worker processes were left running"
