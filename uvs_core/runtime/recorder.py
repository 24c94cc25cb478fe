"""The run directory: steps.jsonl (one JSON object per control step, written and flushed as the
run goes, so nothing recorded is lost on a crash), goal.json, summary.json, pipeline.yaml and
plots. The format is documented in docs/record-format.md."""

from __future__ import annotations

import errno
import json
import math
import shutil
import time
from pathlib import Path
from typing import Protocol

import numpy as np

from ..config.model import RecordConfig
from ..errors import ConfigError, ExitCode, RunAborted
from ..records import Frame

COMMANDS_FILE = "commands.jsonl"  # every command the arm received, with its time and cause
BYTES_PER_STEP = 8_000  # a step's line is ~5 KB in simulation (with ground truth); with headroom
BYTES_PER_VIDEO_FRAME = 60_000  # MJPG at 640x480
MIN_FREE_BYTES = 20_000_000  # summary, plots, the files of the run directory


def make_run_dir(config: RecordConfig, max_steps: int) -> Path:
    """Create the run directory, or raise a ConfigError on record.dir (exit 2, before any device
    is touched) when it cannot be created or its disk lacks the room the run may need."""
    parent = Path(config.dir)
    base = config.name or time.strftime("%Y%m%d-%H%M%S")
    run_dir, suffix = parent / base, 1
    while run_dir.exists():
        suffix += 1
        run_dir = parent / f"{base}-{suffix}"
    try:
        run_dir.mkdir(parents=True)
        (run_dir / "steps.jsonl").touch()
    except OSError as exc:
        raise ConfigError.at("record.dir", f"cannot create the run directory {run_dir}: {exc.strerror}; "
                             "set record.dir to a writable folder") from None
    needed = MIN_FREE_BYTES + max_steps * (BYTES_PER_STEP + (BYTES_PER_VIDEO_FRAME if config.video else 0))
    free = shutil.disk_usage(run_dir).free
    if free < needed:
        run_dir.joinpath("steps.jsonl").unlink()
        run_dir.rmdir()
        raise ConfigError.at("record.dir", f"{free / 1e6:.0f} MB free on the disk of {parent}, and a run of "
                             f"task.max_steps={max_steps} steps may record {needed / 1e6:.0f} MB: free some space "
                             "or set record.dir to another disk")
    return run_dir


def to_jsonable(value):
    """numpy arrays and scalars to lists and floats; non-finite floats to None (JSON has no NaN)."""
    if isinstance(value, np.ndarray):
        # the per-step cost of a record: a finite float (or int, bool) array's tolist() is already
        # JSON's value, so only an array holding NaN or inf needs walking element by element
        if value.dtype.kind in "biu" or (value.dtype.kind == "f" and np.isfinite(value).all()):
            return value.tolist()
        return to_jsonable(value.tolist())
    if isinstance(value, dict):
        return {str(k): to_jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [to_jsonable(v) for v in value]
    if isinstance(value, (np.floating, float)):
        return float(value) if math.isfinite(value) else None
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.bool_):
        return bool(value)
    return value


class RunObserver(Protocol):
    """Watches a run as it is recorded (e.g. the live view). Called from the recording and feature
    threads, never the controller's: each call must return at once (queue the work elsewhere)."""

    def row(self, row: dict) -> None: ...  # each steps.jsonl row as written (JSON types)

    def frame(self, frame: Frame) -> None: ...  # each frame the feature stage is given


class RunRecorder:
    """Writes the run directory's files. With `in_memory` (record.rows: memory) the step and
    command rows are kept as they come (numpy values, NaN as NaN) in `kept_steps` and
    `kept_commands` instead of being serialised: the cost of a record where nobody reads the file."""

    def __init__(self, run_dir: Path, observer: RunObserver | None = None, in_memory: bool = False):
        self.run_dir = run_dir
        self.in_memory = in_memory
        self.kept_steps: list[dict] = []
        self.kept_commands: list[dict] = []
        if in_memory:
            (run_dir / "steps.jsonl").unlink(missing_ok=True)  # make_run_dir's writability check
        else:
            self._steps = open(run_dir / "steps.jsonl", "w", buffering=1)  # line-buffered: each step reaches disk
            self._commands = open(run_dir / COMMANDS_FILE, "w", buffering=1)
        self.rows = 0
        self.observer = observer

    def step(self, row: dict) -> None:
        if self.in_memory:
            self.kept_steps.append(_snapshot(row))
            self.rows += 1
            if self.observer is not None:
                self.observer.row(to_jsonable(row))  # type: ignore[arg-type]  # a dict stays a dict
            return
        data: dict = to_jsonable(row)  # type: ignore[assignment]  # a dict stays a dict
        try:
            self._steps.write(json.dumps(data) + "\n")
        except OSError as exc:
            raise self._failed(exc, f"recording step {self.rows + 1}", f"the {self.rows} steps before it are in "
                               f"{self.run_dir / 'steps.jsonl'}") from exc
        self.rows += 1
        if self.observer is not None:
            self.observer.row(data)

    def commands(self, received: list[dict]) -> None:
        """Append the commands the arm received (ArmCommands.take_received) to commands.jsonl."""
        if self.in_memory:
            self.kept_commands += [_snapshot(entry) for entry in received]
            return
        try:
            self._commands.writelines(json.dumps(to_jsonable(entry)) + "\n" for entry in received)
        except OSError as exc:
            raise self._failed(exc, "recording the commands sent", f"the steps are in "
                               f"{self.run_dir / 'steps.jsonl'}") from exc

    @staticmethod
    def _failed(exc: OSError, what: str, kept: str) -> RunAborted:
        full = " (the disk is full)" if exc.errno == errno.ENOSPC else ""
        return RunAborted(f"{what} failed{full}: {exc.strerror}; {kept}", exit_code=ExitCode.STAGE_FAILED)

    def write_json(self, name: str, data: dict) -> Path:
        path = self.run_dir / name
        path.write_text(json.dumps(to_jsonable(data), indent=2) + "\n")
        return path

    def write_text(self, name: str, text: str) -> Path:
        path = self.run_dir / name
        path.write_text(text)
        return path

    def close(self) -> None:
        if self.in_memory:
            return
        for file in (self._steps, self._commands):
            if not file.closed:
                file.close()


def _snapshot(row: dict) -> dict:
    """The row with its top-level arrays copied: a stage may reuse an array it handed on."""
    return {key: value.copy() if isinstance(value, np.ndarray) else value for key, value in row.items()}


def read_steps(run_dir: Path) -> list[dict]:
    """The recorded steps; a last line cut short by a crash is skipped."""
    return read_lines(Path(run_dir) / "steps.jsonl")


def read_commands(run_dir: Path) -> list[dict] | None:
    """The commands the arm received (commands.jsonl), or None for a record without them."""
    path = Path(run_dir) / COMMANDS_FILE
    return read_lines(path) if path.exists() else None


def read_lines(path: Path) -> list[dict]:
    """One JSON object a line; a last line cut short by a crash is skipped."""
    rows = []
    with open(path) as lines:
        for line in lines:
            try:
                rows.append(json.loads(line))
            except json.JSONDecodeError:
                break
    return rows
