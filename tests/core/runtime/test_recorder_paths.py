"""RunRecorder's two ways of keeping a run (files, or rows in memory) on their edges: commands
reach commands.jsonl as soon as they are recorded, a commands file that cannot be written aborts
the run saying where the steps are, a record kept in memory leaves no empty steps.jsonl behind,
counts every row, keeps every batch of commands and shows its observer the JSON row; an object
array is made JSON element by element. (The rows' content: test_recorder.py.)"""

from __future__ import annotations

import errno
import json
import math

import numpy as np
import pytest

from uvs_core.config.model import RecordConfig
from uvs_core.errors import ExitCode, RunAborted
from uvs_core.runtime.recorder import COMMANDS_FILE, RunRecorder, make_run_dir, to_jsonable


def run_dir(tmp_path):
    return make_run_dir(RecordConfig(dir=str(tmp_path), name="run"), max_steps=10)


def test_each_batch_of_commands_is_on_disk_once_recorded(tmp_path):
    recorder = RunRecorder(run_dir(tmp_path))
    recorder.commands([{"t": 0.5, "u": np.array([0.1, 0.2]), "cause": "control"}])
    lines = (recorder.run_dir / COMMANDS_FILE).read_text().splitlines()  # before close
    assert [json.loads(line) for line in lines] == [{"t": 0.5, "u": [0.1, 0.2], "cause": "control"}]
    recorder.close()


class FullDisk:
    closed = False

    def writelines(self, lines):
        raise OSError(errno.ENOSPC, "No space left on device")


def test_a_commands_file_that_cannot_be_written_aborts_the_run_saying_where_the_steps_are(tmp_path):
    recorder = RunRecorder(run_dir(tmp_path))
    recorder._commands = FullDisk()  # type: ignore[assignment]
    with pytest.raises(RunAborted) as aborted:
        recorder.commands([{"t": 0.5, "u": np.zeros(2), "cause": "stop"}])
    steps = recorder.run_dir / "steps.jsonl"
    assert str(aborted.value) == ("recording the commands sent failed (the disk is full): No space left on device; "
                                  f"the steps are in {steps}")
    assert aborted.value.exit_code == ExitCode.STAGE_FAILED and isinstance(aborted.value.__cause__, OSError)


class Observer:
    def __init__(self):
        self.rows = []

    def row(self, row):
        self.rows.append(row)


def test_a_record_in_memory_leaves_no_steps_file_counts_its_rows_and_keeps_every_command(tmp_path):
    observer = Observer()
    recorder = RunRecorder(run_dir(tmp_path), observer, in_memory=True)  # type: ignore[arg-type]
    assert not (recorder.run_dir / "steps.jsonl").exists()  # make_run_dir's writability check, removed
    for step in (1, 2, 3):
        recorder.step({"step": step, "error_px": np.array([0.5, math.nan])})
        recorder.commands([{"t": 0.02 * step, "cause": "control"}])
    assert recorder.rows == 3 and [entry["t"] for entry in recorder.kept_commands] == [0.02, 0.04, 0.06]
    assert observer.rows == [{"step": step, "error_px": [0.5, None]} for step in (1, 2, 3)]


def test_an_object_array_is_made_json_element_by_element():
    assert to_jsonable(np.array([1.5, None, np.float64(math.inf)], dtype=object)) == [1.5, None, None]
