"""`uvs replay` across re-probes: the estimate seqs start again from 0 after each one, and the
replay must score every step all the same. The kinematic world's stalled run re-probes four
times; its record gets a ground truth made up for the test, J = 2 J_hat (recorded), so that
every score is known by hand: ||J_hat - 2 J_hat|| / ||2 J_hat|| = 0.5."""

from __future__ import annotations

import json

import numpy as np
import pytest

from uvs_core.cli import main
from uvs_core.replay import replay
from uvs_core.runtime.recorder import read_steps
from uvs_core.runtime.runner import run_pipeline
from uvs_core.testing import kinematic_world

FREEZE = "type: failing_proportional, gain: 3.0, fail_at_step: 20, failure: freeze"


@pytest.fixture(scope="module")
def reprobed_run(tmp_path_factory):
    import realtime_fakes

    from uvs_core.host import PluginHost
    host = PluginHost(discover="builtin", disabled=set())
    host.register(realtime_fakes, "realtime_fakes")
    tmp_path = tmp_path_factory.mktemp("replay")
    result = run_pipeline(kinematic_world.fake_pipeline(host, str(tmp_path), mode="lockstep", controller=FREEZE,
                                                        schedule="reprobe_on_stall: true, stall_window_s: 0.5"))
    rows = read_steps(result.run_dir)
    assert len(result.summary["reprobes"]) >= 2 and sum("estimator_init" in r for r in rows) >= 3
    with open(result.run_dir / "steps.jsonl", "w") as lines:
        for row in rows:
            J = 2 * np.asarray(row["J_hat"], float)
            row["truth"] = {"J": J.tolist(), "cam2world": np.eye(4).tolist(), "f": row["f"]}
            lines.write(json.dumps(row) + "\n")
    return host, result.run_dir, rows


def test_the_recorded_estimator_scores_every_step_across_reprobes(reprobed_run):
    host, run_dir, rows = reprobed_run
    result = replay(run_dir, host)
    reprobed_at = [r["step"] for r in rows if "estimator_init" in r][1:]
    assert result.initialisations == len(reprobed_at) + 1
    assert result.scored == len(rows) and len(result.steps) == len(rows)
    for step in result.steps:
        assert step["max_abs_diff"] == 0.0, step
        assert step["error_recorded"] == pytest.approx(0.5) and step["error_replayed"] == pytest.approx(0.5)
    summary = result.summary()
    assert summary["steps_scored"] == summary["steps_scored_against_truth"] == len(rows)
    assert summary["J_hat_error_replayed"] == pytest.approx({"median": 0.5, "max": 0.5})
    assert summary["max_abs_diff_to_recorded"] == 0.0 and summary["recorded_estimator"] == "kalman"


def test_another_estimator_is_scored_on_every_step_too(reprobed_run):
    host, run_dir, rows = reprobed_run
    result = replay(run_dir, host, "broyden", ["estimator.init=explore"])
    assert result.scored == len(rows) and all(s["error_replayed"] is not None for s in result.steps)
    assert result.summary()["initialisations"] == sum("estimator_init" in r for r in rows)


def test_the_output_names_how_many_steps_were_scored(reprobed_run, capsys, tmp_path):
    _, run_dir, rows = reprobed_run
    inits = sum("estimator_init" in r for r in rows)
    assert main(["replay", str(run_dir), "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert (f"{len(rows)} of {len(rows)} steps scored ({len(rows)} against the true Jacobian), {inits} "
            f"initialisations (re-probes: {inits - 1})") in out
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["steps_scored"] == len(rows) and summary["initialisations"] == inits


def test_a_step_whose_estimate_was_never_reached_is_counted_unscored(reprobed_run, tmp_path):
    host, run_dir, rows = reprobed_run
    (tmp_path / "pipeline.yaml").write_text((run_dir / "pipeline.yaml").read_text())
    cut = [dict(r) for r in rows]
    last = cut[-1]
    cut[-1] = {**last, "J_hat_seq": last["J_hat_seq"] + 1000}  # a seq no increment led to
    (tmp_path / "steps.jsonl").write_text("".join(json.dumps(r) + "\n" for r in cut))
    result = replay(tmp_path, host)
    assert result.scored == len(rows) - 1 and result.steps[-1]["max_abs_diff"] is None
    assert result.summary()["max_abs_diff_to_recorded"] == 0.0  # over the scored steps; no crash on the other
