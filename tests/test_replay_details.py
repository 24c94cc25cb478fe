"""`uvs replay` in the cases the other replay tests leave out: the command line itself (the default
output folder, a repeated --set), the options it refuses and where it says they came from, a
record in which no step is scored, the figure's grid, and the recorded truth read back with the
nulls steps.jsonl holds for numbers that were not finite."""

from __future__ import annotations

import json
import math
import shutil
from argparse import Namespace

import numpy as np
import pytest
from projected_run import record_projected_run

from uvs_core.cli import main
from uvs_core.errors import ConfigError
from uvs_core.replay import RecordedTruth, cmd_replay, plot_replay, replay
from uvs_core.runtime.recorder import read_steps


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    return record_projected_run(tmp_path_factory.mktemp("replay_survivors"), steps=20)


def test_without_out_the_command_writes_into_the_run_directory(run_dir, tmp_path, capsys):
    """`uvs replay RUN_DIR`, no --out: the files go to RUN_DIR/replay-TYPE (TYPE the recorded one)."""
    copy = tmp_path / "run"
    shutil.copytree(run_dir, copy)
    assert main(["replay", str(copy)]) == 0
    out = copy / "replay-robust_kalman"
    assert (out / "replay.jsonl").exists() and (out / "summary.json").exists() and (out / "replay.png").exists()
    assert capsys.readouterr().out.splitlines()[-1] == f"  {out / 'replay.jsonl'}, {out / 'replay.png'}"


def test_set_is_repeatable_and_every_option_given_is_replayed(run_dir, uvs_host, tmp_path):
    """Two --set options on the command line: the replay written is the one with both."""
    both = ["estimator.forgetting=0.8", "estimator.initial_information=0.01"]
    assert main(["replay", str(run_dir), "--estimator", "rls", "--set", both[0], "--set", both[1],
                 "--out", str(tmp_path)]) == 0
    written = [json.loads(line)["error_replayed"] for line in (tmp_path / "replay.jsonl").read_text().splitlines()]
    assert written == pytest.approx([s["error_replayed"] for s in replay(run_dir, uvs_host, "rls", both).steps])
    for one in both:
        assert written != pytest.approx([s["error_replayed"] for s in replay(run_dir, uvs_host, "rls", [one]).steps])


def test_an_option_of_another_block_is_refused_by_name(run_dir, capsys):
    """replay takes only estimator options: the first other one is named, with an example."""
    assert main(["replay", str(run_dir), "--set", "estimator.init=explore", "--set", "task.max_steps=3"]) == 2
    assert capsys.readouterr().err.splitlines() == [
        "error: --set 'task.max_steps=3': replay takes estimator options, e.g. --set estimator.forgetting=0.9"]


def test_an_unknown_estimator_type_is_named_with_the_installed_ones(run_dir, uvs_host):
    with pytest.raises(ConfigError) as raised:
        replay(run_dir, uvs_host, "nonesuch")
    problem, = raised.value.problems
    assert problem.key == "--estimator" and problem.message.startswith("unknown estimator type 'nonesuch'; installed: ")
    assert "rls" in problem.message.split("installed: ")[1].split(", ")


def test_an_invalid_option_is_reported_where_it_was_set(run_dir, uvs_host, tmp_path):
    """Given on the command line: the --set option; recorded in the run's pipeline.yaml: its
    file, line and column."""
    with pytest.raises(ConfigError) as raised:
        replay(run_dir, uvs_host, "rls", ["estimator.forgetting=2"])
    assert str(raised.value) == ("estimator.forgetting at --set estimator.forgetting=2: "
                                 "Input should be less than or equal to 1 (got 2)")
    edited = tmp_path / "run"
    shutil.copytree(run_dir, edited)
    text, recorded = (edited / "pipeline.yaml").read_text(), "  measurement_noise_px: 0.05\n"
    assert recorded in text
    (edited / "pipeline.yaml").write_text(text.replace(recorded, "  measurement_noise_px: -1\n"))
    line = text[:text.index(recorded)].count("\n") + 1
    with pytest.raises(ConfigError) as raised:
        replay(edited, uvs_host)
    assert str(raised.value) == (f"estimator.measurement_noise_px at {edited / 'pipeline.yaml'}:{line}:3: "
                                 "Input should be greater than 0 (got -1)")


def test_a_record_in_which_no_step_is_scored_says_so_with_dashes(run_dir, uvs_host, tmp_path, capsys):
    """Every row's estimate seq one the replay never reaches: nothing is compared, so the
    difference to the recorded estimate is '-', not a number."""
    cut = tmp_path / "run"
    shutil.copytree(run_dir, cut)
    rows = read_steps(cut)
    (cut / "steps.jsonl").write_text("".join(json.dumps({**r, "J_hat_seq": r["J_hat_seq"] + 1000}) + "\n"
                                             for r in rows))
    cmd_replay(Namespace(run_dir=cut, estimator="rls", overrides=[], out=tmp_path / "out"), uvs_host)
    lines = capsys.readouterr().out.splitlines()
    assert lines[2] == "                       replayed: -"
    assert lines[3].startswith(f"  0 of {len(rows)} steps scored (0 against the true Jacobian)")
    assert lines[4] == "  max |J_replayed - J_recorded| = - px/rad"
    assert json.loads((tmp_path / "out" / "summary.json").read_text())["max_abs_diff_to_recorded"] is None


def test_the_figure_has_a_faint_grid(run_dir, uvs_host, tmp_path, monkeypatch):
    import matplotlib.pyplot as plt
    drawn = []
    monkeypatch.setattr(plt, "close", drawn.append)  # keep the figure to look at
    plot_replay(replay(run_dir, uvs_host, "rls"), tmp_path / "replay.png")
    figure, = drawn
    axis, = figure.axes
    for line in (*axis.xaxis.get_gridlines(), *axis.yaxis.get_gridlines()):
        assert line.get_visible() and line.get_alpha() == 0.3


def nulled(value, *index):
    """A JSON copy of value with None at index: how steps.jsonl holds a number that was not finite."""
    copy = np.asarray(value, float).tolist()
    inner = copy
    for i in index[:-1]:
        inner = inner[i]
    inner[index[-1]] = None
    return copy


def test_a_null_in_the_recorded_truth_reads_as_nan():
    """The truth a calibrated estimator is given is float arrays, NaN where the record has null:
    the current row's pose, features and Jacobian, and the nearest row's Jacobian."""
    J = [[1.0, 2.0], [3.0, 4.0]]
    rows = [{"q": [0.0, 0.0], "truth": {"cam2world": nulled(np.eye(4), 0, 3), "f": [5.0, None], "J": nulled(J, 1, 0)}},
            {"q": [1.0, 1.0], "truth": {"cam2world": np.eye(4).tolist(), "f": [5.0, 6.0], "J": nulled(J, 0, 1)}}]
    found = RecordedTruth(rows).ground_truth()
    for array, index in ((found.cam2world, (0, 3)), (found.features, (1,)), (found.jacobian, (1, 0))):
        assert array.dtype == float and math.isnan(array[index])
    assert found.cam2world[0, 0] == 1.0 and found.features[0] == 5.0 and found.jacobian[0, 1] == 2.0
    near = RecordedTruth(rows).true_jacobian(np.array([0.9, 1.0]))
    assert near.dtype == float and math.isnan(near[0, 1]) and near[1, 0] == 3.0
