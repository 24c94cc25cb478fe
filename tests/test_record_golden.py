"""Refactors change no behaviour: the paper scenario's lockstep record (steps.jsonl, goal.json) is
bit-identical to the one committed in tests/data/paper_lockstep_record.json (see record_golden.py
for how to rewrite it when a change is meant to alter behaviour)."""

import json

import pytest
from record_golden import GOLDEN, environment, run_and_digest
from simulator import needs_sim


@pytest.mark.slow
@pytest.mark.sim
@needs_sim
def test_the_paper_scenarios_lockstep_record_is_bit_identical_to_the_committed_one(tmp_path):
    golden = json.loads(GOLDEN.read_text())
    here = environment()
    differs = {k: (golden["environment"].get(k), v) for k, v in here.items() if golden["environment"].get(k) != v}
    if differs:
        pytest.skip(f"the committed digest was made with other floating-point paths (committed, here): {differs}")
    record = run_and_digest(tmp_path)
    assert record == {key: golden[key] for key in ("steps", "exit_code", "sha256")}, (
        "the paper scenario's lockstep record changed; if that is meant, run `python tests/record_golden.py "
        "--write` and say why in the commit")
