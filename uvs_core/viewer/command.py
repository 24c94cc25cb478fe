"""The command-line side of the view: `uvs run FILE --view [--view-save FILE.rrd]` and
`uvs view RUN_DIR [--save FILE.rrd]`."""

from __future__ import annotations

import argparse
import signal
import sys
import time
from pathlib import Path

from ..config.load import ValidatedPipeline
from ..errors import ExitCode
from .sinks import DEFAULT_BIND, DEFAULT_PORT, OpenRecording, bind_address, open_recording


def _address(text: str) -> str:
    try:
        return bind_address(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


BIND_HELP = (f"without a display: the address the served recording listens on (default {DEFAULT_BIND}, this "
             "machine only; 0.0.0.0 serves the camera images and robot state to the network)")


def add_run_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--view", action="store_true",
                        help="watch the run live in rerun (the `viewer` extra): spawns the viewer when there is a "
                        "display, else serves the recording for `rerun --connect` (the URL is printed)")
    parser.add_argument("--view-save", type=Path, metavar="FILE.rrd",
                        help="write the live view's recording to this file (needs no viewer; with or without --view)")
    parser.add_argument("--view-port", type=int, default=DEFAULT_PORT, help=f"viewer port (default {DEFAULT_PORT})")
    parser.add_argument("--view-bind", type=_address, default=DEFAULT_BIND, metavar="ADDR", help=BIND_HELP)


def run_viewed(args: argparse.Namespace, pipeline: ValidatedPipeline):
    """run_pipeline with the live view attached; returns its RunResult."""
    from ..runtime.runner import run_pipeline
    from .live import LiveView
    from .logger import RecordLogger
    name = f"{args.file.stem}-{time.strftime('%Y%m%d-%H%M%S')}"
    opened = open_recording(name, live=args.view, save=args.view_save, port=args.view_port, bind=args.view_bind)
    try:
        for where in opened.where:
            print(f"view: {where}", flush=True)
        with LiveView(RecordLogger(opened.recording)) as view:
            result = run_pipeline(pipeline, observer=view)
        print(view.stats.line(), flush=True)
        _hold_server(opened)
    finally:
        opened.close()
    return result


def _hold_server(opened: OpenRecording) -> None:
    """A served recording lives as long as this process: in a terminal, keep it up until Ctrl-C."""
    if opened.served_at is None or not sys.stdin.isatty():
        return
    print(f"view: still serving at {opened.served_at}; Ctrl-C to stop", flush=True)
    try:
        signal.pause()
    except KeyboardInterrupt:
        pass


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("run_dir", type=Path, help="a run directory (steps.jsonl; camera.avi if record.video was on)")
    parser.add_argument("--save", type=Path, metavar="FILE.rrd",
                        help="write the recording to this file instead of showing it")
    parser.add_argument("--port", type=int, default=DEFAULT_PORT, help=f"viewer port (default {DEFAULT_PORT})")
    parser.add_argument("--bind", type=_address, default=DEFAULT_BIND, metavar="ADDR", help=BIND_HELP)


def cmd_view(args: argparse.Namespace, host: object) -> int:
    from .from_run import log_run
    from .logger import RecordLogger
    opened = open_recording(args.run_dir.resolve().name, live=args.save is None, save=args.save, port=args.port,
                            bind=args.bind)
    try:
        counts = log_run(args.run_dir, RecordLogger(opened.recording))
        print(f"view: {counts['rows']} steps, {counts['frames']} frames"
              + (f" ({counts['frames_without_time']} without a capture time: on the frame timeline only)"
                 if counts["frames_without_time"] else "")
              + "; " + "; ".join(opened.where), flush=True)
        _hold_server(opened)
    finally:
        opened.close()
    return ExitCode.OK
