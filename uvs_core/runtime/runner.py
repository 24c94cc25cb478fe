"""Run a validated pipeline end to end: run directory, session, schedule, summary, plots."""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass
from pathlib import Path

import yaml

from ..config.load import ValidatedPipeline
from ..errors import ConfigError, ExitCode, exit_code_for
from .lockstep import run_lockstep
from .progress import Progress
from .realtime import run_realtime
from .recorder import RunObserver, RunRecorder, make_run_dir, to_jsonable
from .servo_run import ServoRun
from .session import RunSession, TerminationSignals
from .stats import RunStats, build_summary

SCHEDULES = {"lockstep": run_lockstep, "realtime": run_realtime}


@dataclass
class RunResult:
    run_dir: Path
    summary: dict
    exit_code: int
    error: BaseException | None = None
    steps: list[dict] | None = None  # record.rows: memory: the step rows (numpy values), else in steps.jsonl
    commands: list[dict] | None = None  # and the commands the arm received, else in commands.jsonl


def run_pipeline(pipeline: ValidatedPipeline, progress_stream=None, observer: RunObserver | None = None) -> RunResult:
    config = pipeline.config
    try:
        run_dir = make_run_dir(config.record, config.task.max_steps)
    except ConfigError as exc:
        raise exc.located(pipeline.where) from None
    recorder = RunRecorder(run_dir, observer, in_memory=config.record.rows == "memory")
    recorder.write_text("pipeline.yaml", yaml.safe_dump(to_jsonable(config.model_dump()), sort_keys=False))
    progress = Progress(config.record.progress, progress_stream)
    wall_start = time.perf_counter()
    error: BaseException | None = None
    run: ServoRun | None = None
    try:
        with TerminationSignals(), RunSession(pipeline) as session:
            run = ServoRun(session, config, recorder, progress)
            SCHEDULES[config.schedule.mode](session, config, run)
            # the session's exit stops the arm on every path out of this block
    except ConfigError as exc:  # found once the stages were connected: say where in the file
        error = exc.located(pipeline.where)
        exit_code = exit_code_for(error)
    except Exception as exc:  # a handled error, or a plugin bug: still record and stop safely, then report
        error, exit_code = exc, exit_code_for(exc)
    else:
        verdict = run.verdict if run is not None else None
        exit_code = verdict.exit_code if verdict is not None else ExitCode.NOT_CONVERGED
    finally:
        if run is not None:
            run.close()
        recorder.close()
        progress.done()
    summary = build_summary(run.stats() if run is not None else RunStats(), error, exit_code,
                            time.perf_counter() - wall_start)
    try:
        recorder.write_json("summary.json", summary)
    except OSError as exc:  # the run is over and the arm stopped: report, do not lose the result
        print(f"warning: could not write {run_dir / 'summary.json'}: {exc.strerror}", file=sys.stderr)
        return RunResult(run_dir, summary, exit_code, error, *_kept(recorder))
    if config.record.plots and recorder.rows and not recorder.in_memory:
        from .plots import plot_run
        plot_run(run_dir)
    return RunResult(run_dir, summary, exit_code, error, *_kept(recorder))


def _kept(recorder: RunRecorder) -> tuple[list[dict] | None, list[dict] | None]:
    return (recorder.kept_steps, recorder.kept_commands) if recorder.in_memory else (None, None)
