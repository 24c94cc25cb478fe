"""`uvs export RUN_DIR --format mcap|rosbag2 [-o OUT]`."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..errors import ExitCode, UvsError
from . import require
from .messages import ExportCounts
from .writers import WRITERS


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("run_dir", type=Path, help="a run directory (steps.jsonl; camera.avi if record.video was on)")
    parser.add_argument("--format", required=True, choices=sorted(WRITERS),
                        help="mcap: one .mcap file; rosbag2: a rosbag2 directory (sqlite3 storage)")
    parser.add_argument("-o", "--output", type=Path,
                        help="where to write (default: RUN_DIR/<run>.mcap or RUN_DIR/rosbag2); must not exist")


def default_output(run_dir: Path, fmt: str) -> Path:
    return run_dir / (f"{run_dir.resolve().name}.mcap" if fmt == "mcap" else "rosbag2")


def export_run(run_dir: Path, fmt: str, output: Path) -> tuple[int, ExportCounts]:
    """Write the run as `fmt` to `output`; returns (messages written, ExportCounts)."""
    require("rosbags")
    if fmt == "mcap":
        require("mcap")
    from rosbags.typesys import Stores, get_typestore

    from .messages import MessageBuilder, run_messages
    if not (run_dir / "steps.jsonl").exists():
        raise UvsError(f"{run_dir}: not a run directory (no steps.jsonl)")
    if output.exists():
        raise UvsError(f"{output} exists: remove it or give another -o")
    typestore = get_typestore(Stores.ROS2_JAZZY)
    counts = ExportCounts()
    written = WRITERS[fmt](output, run_messages(run_dir, MessageBuilder(typestore), counts), typestore)
    return written, counts


def cmd_export(args: argparse.Namespace, host: object) -> int:
    output = args.output or default_output(args.run_dir, args.format)
    written, counts = export_run(args.run_dir, args.format, output)
    note = (f"; {counts.frames_without_time} frames of camera.avi have no capture time (no camera.jsonl) and "
            "were left out" if counts.frames_without_time else "")
    print(f"{output}: {written} messages ({counts.rows} steps, {counts.frames} images){note}")
    return ExitCode.OK
