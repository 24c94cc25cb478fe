"""Run a validated pipeline end to end: run directory, session, schedule, summary, plots."""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass
from pathlib import Path

import yaml

from ..config.load import ValidatedPipeline
from ..errors import ConfigError, ExitCode, UvsError, exit_code_for
from ..faults.camera import injected_counts
from .lockstep import run_lockstep
from .loop import ServoLoop
from .progress import Progress
from .realtime import run_realtime
from .record import RunObserver, RunRecorder, make_run_dir, to_jsonable
from .session import RunSession, TerminationSignals

SCHEDULES = {"lockstep": run_lockstep, "realtime": run_realtime}


@dataclass
class RunResult:
    run_dir: Path
    summary: dict
    exit_code: int
    error: BaseException | None = None


def run_pipeline(pipeline: ValidatedPipeline, progress_stream=None, observer: RunObserver | None = None) -> RunResult:
    config = pipeline.config
    try:
        run_dir = make_run_dir(config.record, config.task.max_steps)
    except ConfigError as exc:
        raise exc.located(pipeline.where) from None
    recorder = RunRecorder(run_dir, observer)
    recorder.write_text("pipeline.yaml", yaml.safe_dump(to_jsonable(config.model_dump()), sort_keys=False))
    progress = Progress(config.record.progress, progress_stream)
    wall_start = time.perf_counter()
    error: BaseException | None = None
    loop = None
    try:
        with TerminationSignals(), RunSession(pipeline) as session:
            loop = ServoLoop(session, config, recorder, progress)
            SCHEDULES[config.schedule.mode](session, config, loop)
            # the session's exit stops the arm on every path out of this block
    except ConfigError as exc:  # found once the stages were connected: say where in the file
        error = exc.located(pipeline.where)
        exit_code = exit_code_for(error)
    except Exception as exc:  # a handled error, or a plugin bug: still record and stop safely, then report
        error, exit_code = exc, exit_code_for(exc)
    else:
        exit_code = ExitCode.OK if loop.converged else ExitCode.NOT_CONVERGED
    finally:
        if loop is not None:
            loop.close()
        recorder.close()
        progress.done()
    summary = build_summary(loop, error, exit_code, time.perf_counter() - wall_start, session_stop_failures(loop))
    try:
        recorder.write_json("summary.json", summary)
    except OSError as exc:  # the run is over and the arm stopped: report, do not lose the result
        print(f"warning: could not write {run_dir / 'summary.json'}: {exc.strerror}", file=sys.stderr)
        return RunResult(run_dir, summary, exit_code, error)
    if config.record.plots and recorder.rows:
        from .plots import plot_run
        plot_run(run_dir)
    return RunResult(run_dir, summary, exit_code, error)


def session_stop_failures(loop: ServoLoop | None) -> list[str]:
    return loop.session.stop_failures if loop is not None else []


def build_summary(loop: ServoLoop | None, error: BaseException | None, exit_code: int, wall_s: float,
                  stop_failures: list[str]) -> dict:
    row = loop.last_row if loop is not None else {}
    truth = row.get("truth") or {}
    steps = loop.steps if loop is not None else 0
    timing = loop.timer.summary_ms() if loop is not None else {}
    reason = (f"{type(error).__name__}: {error}" if error is not None and not isinstance(error, UvsError)
              else str(error) if error is not None else loop.end_reason if loop is not None else "")
    return {
        "converged": bool(loop is not None and loop.converged and error is None),
        "end_reason": reason,
        "exit_code": exit_code,
        "steps": steps,
        "sim_time_s": row.get("t"),
        "start_time_s": loop.t_start if loop is not None else None,
        "time_to_converge_s": (row["t"] - loop.t_start
                               if loop is not None and loop.converged and error is None else None),
        "goal_probe_time_s": loop.goal.probe_time_s if loop is not None and loop.goal is not None else None,
        "faults_injected": loop.faults.injected if loop is not None else 0,
        "frames_repeated": loop.frames_repeated if loop is not None else 0,
        "samples_unchanged": loop.tracker.unchanged if loop is not None and loop.tracker is not None else 0,
        "camera_faults_injected": injected_counts(loop.session.camera) if loop is not None else {},
        "outliers_gated": loop.gate.rejected if loop is not None and loop.gate is not None else 0,
        "final_error_px": row.get("error_px"),
        "final_true_error_px": truth.get("error_px"),
        "final_translation_error_mm": truth.get("translation_error_mm"),
        "final_rotation_error_deg": truth.get("rotation_error_deg"),
        "peak_joint_velocity_rad_s": loop.peak_velocity if loop is not None else 0.0,
        "commands_limited": loop.session.guard.counts.as_dict() if loop is not None and loop.session.guard else {},
        "safety_limits": loop.session.guard.limits() if loop is not None and loop.session.guard else None,
        "wall_time_s": wall_s,
        "wall_ms_per_control_step": {name: t["total_s"] * 1000.0 / max(steps, 1) for name, t in timing.items()},
        "reprobes": loop.reprobes if loop is not None else [],
        "timing": timing,
        "schedule_timing": loop.schedule_timing if loop is not None else None,
        "stop_failures": stop_failures,
    }
