"""`uvs replay` on a run recorded on the projection backend: the recorded truth the oracle replays,
the files and lines the command writes, the figure's content, and the records it refuses."""

from __future__ import annotations

import json
import shutil
from argparse import Namespace

import cv2
import numpy as np
import pytest
from projected_run import record_projected_run

from uvs_core.bench.report import J_ERROR_LABEL
from uvs_core.errors import ExitCode, UvsError
from uvs_core.replay import RecordedTruth, cmd_replay, increment_from_row, plot_replay, replay
from uvs_core.runtime.recorder import read_steps


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    return record_projected_run(tmp_path_factory.mktemp("replay"), steps=30)


def test_the_recorded_truth_is_the_current_rows_and_the_nearest_rows_jacobian(run_dir):
    rows = read_steps(run_dir)
    truth = RecordedTruth(rows)
    assert len(truth.rows) == len(rows) and truth.q.shape == (len(rows), 6) and truth.current is rows[0]
    truth.current = rows[5]
    found = truth.ground_truth()
    np.testing.assert_array_equal(found.cam2world, rows[5]["truth"]["cam2world"])
    np.testing.assert_array_equal(found.features, rows[5]["truth"]["f"])
    np.testing.assert_array_equal(found.jacobian, rows[5]["truth"]["J"])
    near = np.asarray(rows[9]["q"]) + 1e-9
    np.testing.assert_array_equal(truth.true_jacobian(near), rows[9]["truth"]["J"])
    none = RecordedTruth([{k: v for k, v in row.items() if k != "truth"} for row in rows[:3]])
    assert none.rows == [] and none.current is None and none.q.shape == (0, 0)
    with pytest.raises(UvsError, match="^the record has no ground truth$"):
        none.ground_truth()


def test_an_increment_is_rebuilt_from_its_row():
    row = {"q0": [0.0, 1.0], "f0": [1.0, 2.0], "t0": 0.5, "q1": [0.5, 1.0], "f1": [2.0, 2.5], "t1": 0.75,
           "after_gap": True}
    increment = increment_from_row(row)
    np.testing.assert_array_equal(increment.dq, [0.5, 0.0])
    np.testing.assert_array_equal(increment.df, [1.0, 0.5])
    assert increment.dt == 0.25 and increment.after_gap


def test_the_oracle_replays_the_recorded_truth(run_dir, uvs_host):
    result = replay(run_dir, uvs_host, "oracle")
    errors = [s["error_replayed"] for s in result.steps if s["error_replayed"] is not None]
    assert result.estimator == "oracle" and result.recorded_estimator == "robust_kalman"
    assert errors and max(errors) < 0.05  # the true J of the nearest recorded joints
    assert result.scored == len(result.steps) == len(read_steps(run_dir))


def test_the_command_writes_its_files_and_says_what_it_scored(run_dir, uvs_host, tmp_path, capsys):
    out = tmp_path / "out"
    assert cmd_replay(Namespace(run_dir=run_dir, estimator="rls", overrides=["estimator.forgetting=0.95"],
                                out=out), uvs_host) == ExitCode.OK
    steps = [json.loads(line) for line in (out / "replay.jsonl").read_text().splitlines()]
    summary = json.loads((out / "summary.json").read_text())
    rows = read_steps(run_dir)
    assert [s["step"] for s in steps] == [r["step"] for r in rows]
    assert summary["estimator"] == "rls" and summary["recorded_estimator"] == "robust_kalman"
    assert summary["steps"] == summary["steps_scored"] == summary["steps_scored_against_truth"] == len(rows)
    assert summary["initialisations"] == 1 and summary["increments"] == sum(len(r["increments"]) for r in rows)
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith(f"replayed {summary['increments']} increments of {len(rows)} steps through rls: ")
    assert " ms per increment in the estimator, " in lines[0] and lines[0].endswith(
        " ms per recorded step in all (reading the record included)")
    recorded, replayed = summary["J_hat_error_recorded"], summary["J_hat_error_replayed"]
    assert lines[1] == f"  ||J_hat - J||/||J||  recorded: median {recorded['median']:.4f}, max {recorded['max']:.4f}"
    assert lines[2] == f"                       replayed: median {replayed['median']:.4f}, max {replayed['max']:.4f}"
    assert lines[3] == (f"  {len(rows)} of {len(rows)} steps scored ({len(rows)} against the true Jacobian), "
                        "1 initialisations (re-probes: 0)")
    assert lines[4] == f"  max |J_replayed - J_recorded| = {summary['max_abs_diff_to_recorded']:.3g} px/rad"
    assert lines[5] == f"  {out / 'replay.jsonl'}, {out / 'replay.png'}"
    assert (out / "replay.png").exists()


def test_the_default_output_folder_is_in_the_run_named_by_the_estimator(run_dir, uvs_host, tmp_path, capsys):
    copy = tmp_path / "run"
    shutil.copytree(run_dir, copy)
    cmd_replay(Namespace(run_dir=copy, estimator=None, overrides=[], out=None), uvs_host)
    assert (copy / "replay-robust_kalman" / "replay.jsonl").exists()
    assert "max |J_replayed - J_recorded| = 0 px/rad" in capsys.readouterr().out  # itself, exactly


def test_the_figure_shows_both_errors_on_a_log_axis(run_dir, uvs_host, tmp_path, monkeypatch):
    import matplotlib.pyplot as plt
    drawn = []
    monkeypatch.setattr(plt, "close", drawn.append)  # keep the figure to look at
    result = replay(run_dir, uvs_host, "broyden")
    result.steps[3]["error_replayed"] = None  # an unscored step is a gap
    target = plot_replay(result, tmp_path / "replay.png")
    figure, = drawn
    axis, = figure.axes
    recorded, replayed = axis.get_lines()
    assert recorded.get_label() == "recorded run: robust_kalman" and replayed.get_label() == "replayed: broyden"
    np.testing.assert_array_equal(recorded.get_xdata(), [s["t"] for s in result.steps])
    assert np.isnan(replayed.get_ydata()[3]) and replayed.get_ydata()[4] == result.steps[4]["error_replayed"]
    assert axis.get_yscale() == "log" and axis.get_xlabel() == "t, s" and axis.get_ylabel() == J_ERROR_LABEL
    assert axis.get_title() == "J_hat against the recorded true Jacobian" and axis.get_legend() is not None
    height, width = cv2.imread(str(target)).shape[:2]
    assert (width, height) == (880, 495)  # 8 x 4.5 in at 110 dpi


def test_records_it_cannot_replay_are_named(run_dir, uvs_host, tmp_path):
    with pytest.raises(UvsError, match="not a run directory .needs steps.jsonl and pipeline.yaml.$"):
        replay(tmp_path, uvs_host)
    bare = tmp_path / "bare"
    shutil.copytree(run_dir, bare)
    rows = read_steps(bare)
    (bare / "steps.jsonl").write_text("".join(json.dumps({k: v for k, v in r.items() if k != "truth"}) + "\n"
                                              for r in rows))
    with pytest.raises(UvsError, match="estimator 'oracle' replays the recorded ground truth, and this run recorded "
                                       r"none \(not a simulation\)$"):
        replay(bare, uvs_host, "oracle")
    assert replay(bare, uvs_host, "rls").scored == len(rows)  # an uncalibrated estimator needs no truth
    old = tmp_path / "old"
    shutil.copytree(run_dir, old)
    (old / "steps.jsonl").write_text("".join(json.dumps({k: v for k, v in r.items() if k != "increments"}) + "\n"
                                             for r in rows))
    with pytest.raises(UvsError, match="the record has no increments .record format 1"):
        replay(old, uvs_host)
    with pytest.raises(UvsError, match="no increments"):
        (old / "steps.jsonl").write_text("")
        replay(old, uvs_host)


def test_a_replay_results_numbers_by_hand():
    from uvs_core.replay import ReplayResult
    steps = [{"step": 1, "t": 0.0, "error_recorded": 0.5, "error_replayed": None, "max_abs_diff": None},
             {"step": 2, "t": 0.1, "error_recorded": 0.1, "error_replayed": 0.3, "max_abs_diff": 2.0},
             {"step": 3, "t": 0.2, "error_recorded": 0.3, "error_replayed": 0.2, "max_abs_diff": 4.0},
             {"step": 4, "t": 0.3, "error_recorded": None, "error_replayed": 0.1, "max_abs_diff": 1.0}]
    result = ReplayResult(steps, increments=8, update_wall_s=0.004, estimator="rls", total_wall_s=0.02,
                          recorded_estimator="kalman", initialisations=2)
    assert result.scored == 3
    assert result.ms_per_increment == pytest.approx(0.5) and result.ms_per_step == pytest.approx(5.0)
    assert result.summary() == {
        "estimator": "rls", "recorded_estimator": "kalman", "steps": 4, "steps_scored": 3,
        "steps_scored_against_truth": 3, "initialisations": 2, "increments": 8,
        "ms_per_increment": pytest.approx(0.5), "ms_per_step": pytest.approx(5.0),
        "J_hat_error_recorded": {"median": pytest.approx(0.3), "max": 0.5},
        "J_hat_error_replayed": {"median": pytest.approx(0.2), "max": 0.3},
        "max_abs_diff_to_recorded": 4.0}
    empty = ReplayResult([], increments=0, update_wall_s=0.0, estimator="rls", total_wall_s=0.01)
    assert empty.ms_per_increment == 0.0 and empty.ms_per_step == pytest.approx(10.0)
    summary = empty.summary()
    assert summary["J_hat_error_recorded"] is None and summary["max_abs_diff_to_recorded"] is None
    assert summary["recorded_estimator"] == "?" and summary["initialisations"] == 0
