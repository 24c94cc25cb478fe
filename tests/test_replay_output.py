"""`uvs replay`'s output in the cases test_replay_command.py leaves out: the estimator options given
on the command line are the ones replayed, an output folder several levels deep, the summary's
layout, and a record without truth (nothing to score against, said as "-")."""

from __future__ import annotations

import json
import shutil
from argparse import Namespace

import pytest
from projected_run import record_projected_run

from uvs_core.replay import cmd_replay, replay
from uvs_core.runtime.recorder import read_steps


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    return record_projected_run(tmp_path_factory.mktemp("replay_output"), steps=20)


def test_the_options_given_are_replayed_into_a_deep_folder(run_dir, uvs_host, tmp_path, capsys):
    out = tmp_path / "a" / "b" / "c"
    cmd_replay(Namespace(run_dir=run_dir, estimator="rls", overrides=["estimator.forgetting=0.8"], out=out), uvs_host)
    written = [json.loads(line) for line in (out / "replay.jsonl").read_text().splitlines()]
    given = replay(run_dir, uvs_host, "rls", ["estimator.forgetting=0.8"]).steps
    default = replay(run_dir, uvs_host, "rls").steps
    assert [s["error_replayed"] for s in written] == pytest.approx([s["error_replayed"] for s in given])
    assert [s["error_replayed"] for s in written] != pytest.approx([s["error_replayed"] for s in default])
    text = (out / "summary.json").read_text()
    assert text.startswith('{\n  "estimator": "rls",\n') and text.endswith("}\n")


def test_a_record_without_truth_scores_nothing_against_it(run_dir, uvs_host, tmp_path, capsys):
    bare = tmp_path / "bare"
    shutil.copytree(run_dir, bare)
    rows = read_steps(bare)
    (bare / "steps.jsonl").write_text("".join(json.dumps({k: v for k, v in r.items() if k != "truth"}) + "\n"
                                              for r in rows))
    cmd_replay(Namespace(run_dir=bare, estimator="rls", overrides=[], out=tmp_path / "out"), uvs_host)
    lines = capsys.readouterr().out.splitlines()
    assert lines[1] == "  ||J_hat - J||/||J||  recorded: -"
    assert lines[2] == "                       replayed: -"
    assert lines[3].endswith("steps scored (0 against the true Jacobian), 1 initialisations (re-probes: 0)")
