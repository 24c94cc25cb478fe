"""The `uvs` command line. Handled errors print one line per problem and exit non-zero;
--debug shows tracebacks."""

from __future__ import annotations

import argparse
import json
import os
import sys
import traceback
from pathlib import Path

from . import DISTRIBUTION, __version__
from .errors import ConfigError, ExitCode, UvsError, exit_code_for


def build_parser(host) -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="uvs", description="Uncalibrated visual servoing pipelines.")
    parser.add_argument("--debug", action="store_true", help="show tracebacks of handled errors")
    parser.add_argument("--version", action="version", version=f"uvs ({DISTRIBUTION}) {__version__}")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    run = commands.add_parser("run", help="run a pipeline file")
    run.add_argument("file", type=Path, help="the pipeline file (YAML, docs/pipelines.md)")
    run.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY.PATH=VALUE",
                     help="override an option, e.g. --set controller.gain=0.3 (repeatable)")
    from .viewer import command as view_command
    view_command.add_run_arguments(run)
    run.set_defaults(handler=cmd_run)

    validate = commands.add_parser("validate", help="check a pipeline file and report every problem")
    validate.add_argument("file", type=Path, help="the pipeline file (YAML, docs/pipelines.md)")
    validate.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY.PATH=VALUE",
                          help="override an option, as for uvs run (repeatable)")
    validate.set_defaults(handler=cmd_validate)

    plugins = commands.add_parser("plugins", help="list installed plugins and their stages")
    plugins.add_argument("--json", action="store_true", help="machine-readable output")
    plugins.set_defaults(handler=cmd_plugins)

    schema = commands.add_parser("schema", help="write the JSON Schemas of pipeline (with every installed plugin) "
                                 "and suite files")
    schema.add_argument("--dir", type=Path, default=Path("schemas"), help="where to write them (default: schemas/)")
    schema.add_argument("--check", action="store_true", help="fail if the files on disk are out of date")
    schema.set_defaults(handler=cmd_schema)

    plot = commands.add_parser("plot", help="(re)draw the Fig. 5 panels of a run directory")
    plot.add_argument("run_dir", type=Path, help="a run directory (steps.jsonl)")
    plot.set_defaults(handler=cmd_plot)

    from . import replay as replay_command
    from .bench import command as bench_command
    bench = commands.add_parser("bench", help="run a benchmark suite (or `uvs bench report RESULTS`)")
    bench_command.add_arguments(bench)
    bench.set_defaults(handler=bench_command.cmd_bench)

    from .tune import command as tune_command
    tune = commands.add_parser("tune", help="an Optuna search over pipeline options, scored by a bench suite")
    tune_command.add_arguments(tune)
    tune.set_defaults(handler=tune_command.cmd_tune)

    replay = commands.add_parser("replay", help="feed a recorded run's increments through an estimator, offline")
    replay_command.add_arguments(replay)
    replay.set_defaults(handler=replay_command.cmd_replay)

    from .export import command as export_command
    export = commands.add_parser("export", help="a recorded run as ROS 2 messages: an MCAP file or a rosbag2 directory")
    export_command.add_arguments(export)
    export.set_defaults(handler=export_command.cmd_export)

    view = commands.add_parser("view", help="a recorded run directory in the rerun viewer (or as an .rrd file)")
    view_command.add_arguments(view)
    view.set_defaults(handler=view_command.cmd_view)

    for name, help_text, add_arguments, run_command in host.commands():
        sub = commands.add_parser(name, help=help_text)
        add_arguments(sub)
        sub.set_defaults(handler=lambda args, host, _run=run_command: _run(args))
    return parser


def cmd_validate(args, host) -> int:
    from .config import load_pipeline
    pipeline = load_pipeline(args.file, host, args.overrides)
    print_notes(pipeline.notes)
    blocks = ", ".join(f"{block}={cls.name}" for block, cls in pipeline.stage_classes.items())
    print(f"{args.file}: valid ({blocks})")
    return ExitCode.OK


def print_notes(notes) -> None:
    for note in notes:
        print(f"note: {note}", file=sys.stderr)


def cmd_run(args, host) -> int:
    from .config import load_pipeline
    from .runtime.report import print_summary
    from .runtime.runner import run_pipeline
    pipeline = load_pipeline(args.file, host, args.overrides)
    print_notes(pipeline.notes)
    if args.view or args.view_save is not None:
        from .viewer.command import run_viewed
        result = run_viewed(args, pipeline)
    else:
        result = run_pipeline(pipeline)
    print_summary(result)
    if result.error is not None and args.debug:
        traceback.print_exception(result.error)
    return result.exit_code


def cmd_plugins(args, host) -> int:
    from .plugin_listing import plugin_rows
    rows = plugin_rows(host)
    if args.json:
        print(json.dumps(rows, indent=2))
        return ExitCode.OK
    for row in rows:
        stages = ", ".join(f"{s['kind']}:{s['name']}" + (" (calibrated baseline, simulation only)"
                                                         if s.get("calibrated_baseline") else "")
                           for s in row["stages"]) or "-"
        status = row["status"] + (f" ({row['error']})" if row["error"] else "")
        print(f"{row['name']:<16} {row['package']} {row['version']:<8} {status:<8} {stages}")
    return ExitCode.OK


def cmd_schema(args, host) -> int:
    from .schema import schema_files
    if not args.check:
        args.dir.mkdir(parents=True, exist_ok=True)
    for name, text in schema_files(host).items():
        path = args.dir / name
        if args.check:
            if not path.exists() or path.read_text() != text:
                raise UvsError(f"{path} is out of date with the installed plugins: run `uvs schema` and commit it")
            print(f"{path}: up to date")
        else:
            path.write_text(text)
            print(f"wrote {path}")
    return ExitCode.OK


def cmd_plot(args, host) -> int:
    from .runtime.plots import plot_run
    if not (args.run_dir / "steps.jsonl").exists():
        raise UvsError(f"{args.run_dir}: not a run directory (no steps.jsonl)")
    for path in plot_run(args.run_dir):
        print(path)
    return ExitCode.OK


def main(argv: list[str] | None = None) -> int:
    from .host import PluginHost
    argv = sys.argv[1:] if argv is None else argv
    debug = "--debug" in argv
    try:
        host = PluginHost()
        args = build_parser(host).parse_args(argv)
        return args.handler(args, host)
    except (UvsError, KeyboardInterrupt) as exc:
        if isinstance(exc, ConfigError):
            print_notes(exc.notes)
            problems = exc.problems
        else:
            problems = [exc if isinstance(exc, UvsError) else "interrupted"]
        for problem in problems:
            print(f"error: {problem}", file=sys.stderr)
        if debug:
            traceback.print_exc()
        return exit_code_for(exc)
    except BrokenPipeError:  # `uvs plugins --json | head`: the reader left; nothing to report
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # no second error at exit's flush
        return ExitCode.OK
    except Exception as exc:  # a bug in uvs or a plugin: say so in one line, the traceback on request
        print(f"error: internal error: {type(exc).__name__}: {exc} (a bug in uvs or a plugin: please report it "
              "with the output of --debug)", file=sys.stderr)
        if debug:
            traceback.print_exc()
        return exit_code_for(exc)


if __name__ == "__main__":
    sys.exit(main())
