"""The results file (uvs_core/bench/results.py): rows appended a line each, a line a kill cut short
ended so it stays one bad line, an empty file left as it is, the latest row of each trial."""

from __future__ import annotations

import numpy as np

from uvs_core.bench.results import ResultsFile, latest_by_key, read_results


def test_a_new_file_in_a_new_folder_gets_one_line_per_row(tmp_path):
    path = tmp_path / "deep" / "er" / "r.jsonl"
    results = ResultsFile(path)
    assert path.parent.is_dir() and not path.exists()
    results.append({"key": "a", "x": np.float64(1.5), "v": np.arange(2)})
    results.append({"key": "b"})
    assert path.read_text() == '{"key": "a", "x": 1.5, "v": [0, 1]}\n{"key": "b"}\n'


def test_a_line_cut_short_by_a_kill_is_ended_and_stays_one_bad_line(tmp_path):
    path = tmp_path / "r.jsonl"
    path.write_bytes(b'{"key": "a"}\n{"key": "b", "x": 1')  # killed mid-write
    results = ResultsFile(path)
    assert path.read_bytes() == b'{"key": "a"}\n{"key": "b", "x": 1\n'
    results.append({"key": "c"})
    assert [row["key"] for row in read_results(path)] == ["a", "c"]


def test_a_whole_or_empty_file_is_left_as_it_is(tmp_path):
    whole, empty = tmp_path / "whole.jsonl", tmp_path / "empty.jsonl"
    whole.write_bytes(b'{"key": "a"}\n')
    empty.write_bytes(b"")
    ResultsFile(whole), ResultsFile(empty)
    assert whole.read_bytes() == b'{"key": "a"}\n' and empty.read_bytes() == b""


def test_the_latest_row_of_each_trial_and_no_file_is_no_rows(tmp_path):
    assert read_results(tmp_path / "none.jsonl") == []
    rows = [{"key": "a", "n": 1}, {"key": "b", "n": 2}, {"no key": True}, {"key": "a", "n": 3}]
    assert latest_by_key(rows) == {"a": {"key": "a", "n": 3}, "b": {"key": "b", "n": 2}}
