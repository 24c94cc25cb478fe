"""`uvs replay` in the cases the other replay tests leave out: the command line itself (the default
output folder, a repeated --set), the options it refuses and where it says they came from, a
record in which no step is scored, the figure's grid, and the recorded truth read back with the
nulls steps.jsonl holds for numbers that were not finite."""

from __future__ import annotations

import json
import math
import shutil
import time
from argparse import Namespace

import numpy as np
import pytest
from projected_run import record_projected_run
from pydantic import BaseModel, ConfigDict

import uvs_core.replay as replay_module
from uvs_core.cli import main
from uvs_core.context import seeded_rng
from uvs_core.errors import ConfigError, UvsError
from uvs_core.estimation import Estimator
from uvs_core.host import PluginHost
from uvs_core.replay import (
    RecordedTruth,
    cmd_replay,
    load_estimator,
    plot_replay,
    recorded_estimator_type,
    recorded_pipeline,
    replay,
)
from uvs_core.runtime.recorder import read_steps
from uvs_plugins.estimators.rls import RecursiveLeastSquares, RlsConfig


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    return record_projected_run(tmp_path_factory.mktemp("replay_survivors"), steps=20)


def copied_run(run_dir, tmp_path):
    """A copy of the recorded run to edit, and its rows."""
    copy = tmp_path / "run"
    shutil.copytree(run_dir, copy)
    return copy, read_steps(copy)


def write_rows(run, rows) -> None:
    (run / "steps.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))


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
    cut, rows = copied_run(run_dir, tmp_path)
    write_rows(cut, [{**r, "J_hat_seq": r["J_hat_seq"] + 1000} for r in rows])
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


@pytest.mark.parametrize("content, problem", [
    (b"- a list\n- of steps\n", "{dir}/pipeline.yaml:1:1: a pipeline file must be a mapping of sections"),
    (b"estimator:\n  type: rls\n  # caf\xe9\n", "{dir}/pipeline.yaml:3:1: not a UTF-8 text file (byte 30: "
                                                 "b'\\xe9'); a pipeline file is YAML text"),
    (b"task: {}\n", "estimator at {dir}/pipeline.yaml: the recorded pipeline has no estimator block with a type: "
                    "give --estimator TYPE")],
    ids=["not a mapping", "not UTF-8", "no estimator"])
def test_a_damaged_recorded_pipeline_is_named_with_what_to_fix(run_dir, tmp_path, capsys, content, problem):
    damaged = tmp_path / "run"
    shutil.copytree(run_dir, damaged)
    (damaged / "pipeline.yaml").write_bytes(content)
    assert main(["replay", str(damaged), "--set", "estimator.forgetting=0.9"]) == 2
    assert capsys.readouterr().err.strip() == "error: " + problem.format(dir=damaged)


def test_an_unknown_option_is_named_with_the_plugins_keys(run_dir, uvs_host):
    with pytest.raises(ConfigError) as raised:
        replay(run_dir, uvs_host, "rls", ["estimator.nonesuch=1"])
    assert str(raised.value) == ("estimator.nonesuch at --set estimator.nonesuch=1: unknown key for plugin 'rls'; "
                                 "allowed keys: init, explore_step_rad, min_dq_rad, forgetting, mode, max_covariance, "
                                 "initial_information, measurement_noise_px")


@pytest.mark.parametrize("schedule, seed", [("schedule:\n  seed: 7\n", 7), ("schedule:\n  rate_factor: 2\n", 0),
                                            ("schedule: null\n", 0), ("", 0)],
                         ids=["recorded", "no seed", "null", "no schedule"])
def test_the_replay_is_seeded_from_the_recorded_schedule(tmp_path, uvs_host, schedule, seed):
    (tmp_path / "pipeline.yaml").write_text("estimator:\n  type: rls\n" + schedule)
    estimator, got = load_estimator(tmp_path, uvs_host, None, [])
    assert got == seed and type(got) is int and estimator.name == "rls"


@pytest.mark.parametrize("block, recorded", [("{type: rls}", "rls"), ("{init: explore}", "?"), ("3", "?")])
def test_the_recorded_estimator_type_is_the_blocks_or_a_question_mark(tmp_path, block, recorded):
    (tmp_path / "pipeline.yaml").write_text(f"estimator: {block}\n")
    assert recorded_estimator_type(tmp_path) == recorded


def test_a_pipeline_that_is_no_mapping_is_a_problem_of_the_whole_file(tmp_path):
    (tmp_path / "pipeline.yaml").write_text("- a list\n")
    with pytest.raises(ConfigError) as raised:
        recorded_pipeline(tmp_path)
    assert [(p.key, p.where) for p in raised.value.problems] == [("", f"{tmp_path / 'pipeline.yaml'}:1:1")]


@pytest.mark.parametrize("missing", ["steps.jsonl", "pipeline.yaml"])
def test_a_folder_without_the_record_or_the_pipeline_is_no_run_directory(run_dir, tmp_path, uvs_host, missing):
    copy = tmp_path / "run"
    shutil.copytree(run_dir, copy)
    (copy / missing).unlink()
    with pytest.raises(UvsError) as raised:
        replay(copy, uvs_host)
    assert str(raised.value) == f"{copy}: not a run directory (needs steps.jsonl and pipeline.yaml)"


@pytest.mark.parametrize("rows_without", [slice(None), slice(0, 1)], ids=["every row", "the first row"])
def test_a_record_without_increments_is_refused_with_what_to_do(run_dir, tmp_path, uvs_host, rows_without):
    copy, rows = copied_run(run_dir, tmp_path)
    for row in rows[rows_without]:
        del row["increments"]
    write_rows(copy, rows)
    with pytest.raises(UvsError) as raised:
        replay(copy, uvs_host)
    assert str(raised.value) == (f"{copy}: the record has no increments (record format 1, before uvs recorded "
                                 "them): run the pipeline again to replay it")


@pytest.mark.wall_clock  # bounds the update time it counts
def test_the_estimator_runs_with_the_recorded_seed_and_its_update_time_is_counted(run_dir, uvs_host, monkeypatch):
    """The replayed estimator gets the run's seed, its own stream of it and no truth (it is not
    calibrated); update_wall_s is the time in its initialize and update calls (each made to
    take 5 ms here), total_wall_s the whole replay's."""
    seen, pause = {}, 0.005

    def spied(*args):
        estimator, _ = load_estimator(*args)
        start_run, initialize, update = estimator.start_run, estimator.initialize, estimator.update
        estimator.start_run = lambda context: (seen.setdefault("context", context), start_run(context))
        estimator.initialize = lambda *a: (time.sleep(pause), initialize(*a))[1]
        estimator.update = lambda *a: (time.sleep(pause), update(*a))[1]
        return estimator, 7

    monkeypatch.setattr(replay_module, "load_estimator", spied)
    result = replay(run_dir, uvs_host, "rls")
    context = seen["context"]
    assert context.seed == 7 and context.truth is None
    assert context.rng.random(3).tolist() == seeded_rng(7, "estimator").random(3).tolist()
    calls = result.increments + result.initialisations
    # a sleep may end a few microseconds short of its time on the clock that measures it
    assert result.increments >= 2 and 0.9 * calls * pause <= result.update_wall_s < calls * pause + 0.8
    assert result.update_wall_s <= result.total_wall_s < 60


def test_a_truth_reading_estimator_sees_the_truth_of_the_row_it_replays(run_dir, tmp_path, uvs_host):
    """tracking_oracle reads the current row's true J: replayed, its estimate is exact on every
    row whose increment it took with that row's truth; a row recorded without truth leaves the
    last one current."""
    copy, rows = copied_run(run_dir, tmp_path)
    moved = [k for k, row in enumerate(rows) if row["increments"]]
    for k in moved[1::3]:
        rows[k]["truth"] = None
    write_rows(copy, rows)
    result = replay(copy, uvs_host, "tracking_oracle")
    exact = [result.steps[k]["error_replayed"] for k in moved if rows[k]["truth"] is not None]
    assert len(exact) >= 4 and max(exact) < 1e-12


class RlsWindow(BaseModel):
    model_config = ConfigDict(extra="forbid")
    length: int = 3


class NestedRlsConfig(RlsConfig):
    window: RlsWindow = RlsWindow()


class NestedRls(RecursiveLeastSquares, Estimator[NestedRlsConfig]):
    """An estimator plugin whose options hold a block."""

    name = "nested_rls"


def test_an_unknown_key_of_a_nested_block_is_named_with_that_blocks_keys(tmp_path):
    host = PluginHost()
    host.registry.add(NestedRls, "tests")
    (tmp_path / "pipeline.yaml").write_text("estimator:\n  type: nested_rls\n  window:\n    size: 4\n")
    with pytest.raises(ConfigError) as raised:
        load_estimator(tmp_path, host, None, [])
    assert [(p.key, p.message) for p in raised.value.problems] == [
        ("estimator.window.size", "unknown key for plugin 'nested_rls'; allowed keys: length")]


def test_a_reinitialised_oracle_starts_from_the_truth_of_its_row(run_dir, tmp_path, uvs_host):
    """A re-probe's row carries estimator_init: the oracle's initialize reads that row's true J,
    so its first estimate after the re-probe is exact."""
    copy, rows = copied_run(run_dir, tmp_path)
    later = len(rows) // 2
    rows[later] = {**rows[later], "estimator_init": rows[0]["estimator_init"], "increments": [], "J_hat_seq": 0}
    assert rows[later]["truth"]["J"] != rows[0]["truth"]["J"]
    write_rows(copy, rows)
    result = replay(copy, uvs_host, "oracle")
    assert result.initialisations == 2 and result.steps[later]["error_replayed"] == 0.0


def test_a_null_in_a_recorded_estimate_or_joint_position_reads_as_nan(run_dir, tmp_path, uvs_host):
    """The recorded J_hat with a null (an estimate that was not finite) is compared as NaN, not
    refused; a null joint position is NaN in the truth's table of positions."""
    copy, rows = copied_run(run_dir, tmp_path)
    rows[3] = {**rows[3], "J_hat": nulled(rows[3]["J_hat"], 0, 0)}
    write_rows(copy, rows)
    steps = replay(copy, uvs_host).steps
    assert math.isnan(steps[3]["max_abs_diff"]) and not math.isnan(steps[2]["max_abs_diff"])
    truth = RecordedTruth([{**rows[0], "q": nulled(rows[0]["q"], 1)}, rows[1]])
    assert truth.q.dtype == float and math.isnan(truth.q[0, 1])
