"""`uvs view RUN_DIR`: a recorded run directory (docs/record-format.md) as the recording the live
view gives: its steps.jsonl rows, then its camera.avi frames when `record.video` was on."""

from __future__ import annotations

from pathlib import Path

from ..errors import UvsError
from ..runtime.recorder import read_steps
from ..runtime.video import read_video
from .logger import RecordLogger


def log_run(run_dir: Path, logger: RecordLogger) -> dict[str, int]:
    """Log every row and frame of `run_dir`; returns how many of each (and frames without a time)."""
    if not (run_dir / "steps.jsonl").exists():
        raise UvsError(f"{run_dir}: not a run directory (no steps.jsonl)")
    counts = {"rows": 0, "frames": 0, "frames_without_time": 0}
    for row in read_steps(run_dir):
        logger.row(row)
        counts["rows"] += 1
    for index, t, image in read_video(run_dir):
        logger.frame(index, t, image)
        counts["frames"] += 1
        counts["frames_without_time"] += t is None
    return counts
