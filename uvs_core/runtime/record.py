"""The run directory: steps.jsonl (one JSON object per control step, written and flushed as the
run goes, so nothing recorded is lost on a crash), goal.json, summary.json, pipeline.yaml and
plots. The format is documented in docs/record-format.md."""

from __future__ import annotations

import json
import math
import time
from pathlib import Path

import numpy as np

from ..config.model import RecordConfig


def make_run_dir(config: RecordConfig) -> Path:
    parent = Path(config.dir)
    base = config.name or time.strftime("%Y%m%d-%H%M%S")
    run_dir, suffix = parent / base, 1
    while run_dir.exists():
        suffix += 1
        run_dir = parent / f"{base}-{suffix}"
    run_dir.mkdir(parents=True)
    return run_dir


def to_jsonable(value):
    """numpy arrays and scalars to lists and floats; non-finite floats to None (JSON has no NaN)."""
    if isinstance(value, np.ndarray):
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


class RunRecorder:
    def __init__(self, run_dir: Path):
        self.run_dir = run_dir
        self._steps = open(run_dir / "steps.jsonl", "w", buffering=1)  # line-buffered: each step reaches disk
        self.rows = 0

    def step(self, row: dict) -> None:
        self._steps.write(json.dumps(to_jsonable(row)) + "\n")
        self.rows += 1

    def write_json(self, name: str, data: dict) -> Path:
        path = self.run_dir / name
        path.write_text(json.dumps(to_jsonable(data), indent=2) + "\n")
        return path

    def write_text(self, name: str, text: str) -> Path:
        path = self.run_dir / name
        path.write_text(text)
        return path

    def close(self) -> None:
        if not self._steps.closed:
            self._steps.close()


def read_steps(run_dir: Path) -> list[dict]:
    """The recorded steps; a last line cut short by a crash is skipped."""
    rows = []
    with open(Path(run_dir) / "steps.jsonl") as lines:
        for line in lines:
            try:
                rows.append(json.loads(line))
            except json.JSONDecodeError:
                break
    return rows
