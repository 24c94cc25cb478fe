"""One trial: a (variant, scenario, seed) of a suite, run as a worker process (or a Ray task)
runs it. `run_trial` never raises for a failing trial: the error becomes a failed row."""

from __future__ import annotations

import hashlib
import json
import shutil
import sys
import time
import traceback
import typing
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..capabilities import RandomStarts
from ..errors import ExitCode
from .excursion import excursion_metrics
from .suite import LoadedSuite, RandomStart

# J_hat error along the path is kept at these fractions of a run's control steps (0 = first step)
PATH_FRACTIONS = np.linspace(0.0, 1.0, 21)


@dataclass(frozen=True)
class Trial:
    """Everything a worker needs, as plain data, so it pickles to processes and to Ray tasks on
    other machines: the pipeline travels as its text, not as a path."""

    suite: str
    variant: str
    scenario: str
    seed: int
    pipeline_name: str  # where the text came from, for messages
    pipeline_text: str
    overrides: tuple[str, ...]
    random_start: dict | None
    runs_dir: str  # kept run directories go here, on the machine that ran the trial
    keep_run: str
    spec: str  # see trial_spec
    code: str  # see code_digest

    @property
    def key(self) -> str:
        return f"{self.variant}/{self.scenario}/{self.seed}"

    def head(self) -> dict:
        """The fields every result row of this trial starts with."""
        return {"key": self.key, "spec": self.spec, "code": self.code, "suite": self.suite, "variant": self.variant,
                "scenario": self.scenario, "seed": self.seed}


# uvs_core modules that do not take part in a run: changing them changes no result.
NOT_IN_A_RUN = ("bench/", "testing/", "cli.py", "replay.py", "schema.py", "plugin_listing.py",
                "runtime/plots.py", "runtime/report.py")


def code_digest(stage_classes) -> str:
    """A digest of the code a trial runs: uvs_core's run-time modules and the whole package of
    each stage's plugin (a third-party one too). Results of other code are not results of this
    code, so a rerun after a change runs the trial again; a change to the report does not."""
    import uvs_core
    digest = hashlib.sha256()
    core = Path(uvs_core.__file__).parent
    files = [p for p in core.rglob("*.py") if not str(p.relative_to(core)).startswith(NOT_IN_A_RUN)]
    for cls in stage_classes:
        files += _package_files(sys.modules[cls.__module__.split(".")[0]])
    for path in sorted(set(files)):
        digest.update(path.name.encode() + path.read_bytes())
    return digest.hexdigest()[:12]


def _package_files(top) -> list[Path]:
    """The files of a top-level module's code: every file of a package (a namespace package's, in
    each of its folders) that a run reads, its data (a URDF, a fitted model) and C sources too, but
    not what a build or an import leaves (bytecode, compiled extensions: they differ from machine
    to machine); or the module's own file (a compiled one's too)."""
    if hasattr(top, "__path__"):
        return sorted(path for folder in top.__path__ for path in Path(folder).rglob("*")
                      if path.is_file() and path.suffix not in BUILT)
    return [Path(top.__file__)] if getattr(top, "__file__", None) else []


BUILT = (".pyc", ".pyo", ".so", ".pyd", ".dylib", ".dll", ".o")  # a build's or an import's output (__pycache__ too)


def trial_spec(text: str, overrides, random_start, seed: int, code: str) -> str:
    """A digest of what decides a trial's outcome: a stored result with another spec is stale (the
    suite, the pipeline or the code changed) and is run again."""
    return hashlib.sha256(json.dumps([text, list(overrides), random_start, seed, code], sort_keys=True)
                          .encode()).hexdigest()[:16]


def expand(loaded: LoadedSuite, runs_dir: Path) -> list[Trial]:
    """Every (variant, scenario, seed) of the suite, scenario by scenario (so a partial run
    already has every variant of the first scenarios)."""
    suite, trials = loaded.suite, []
    for scenario in suite.scenarios:
        count = scenario.trials or suite.trials
        random = scenario.start.random if isinstance(scenario.start, RandomStart) else None
        for variant in suite.variants:
            if not loaded.runs(variant, scenario):
                continue
            path = loaded.pipeline_path(variant)
            text, overrides = path.read_text(), loaded.overrides(variant, scenario)
            code = code_digest(loaded.pipelines[(variant.name, scenario.name)].stage_classes.values())
            for seed in range(suite.first_seed, suite.first_seed + count):
                trials.append(Trial(suite.name, variant.name, scenario.name, seed, str(path), text, overrides, random,
                                    str(runs_dir), suite.keep_runs, trial_spec(text, overrides, random, seed, code),
                                    code))
    scenario_index = {scenario.name: i for i, scenario in enumerate(suite.scenarios)}
    return sorted(trials, key=lambda t: (scenario_index[t.scenario], t.seed))  # stable: a seed's variants together


_HOST = None


def _host():
    """One plugin host per worker process (loading the entry points takes a while)."""
    global _HOST
    if _HOST is None:
        from ..host import PluginHost
        _HOST = PluginHost()
    return _HOST


def run_trial(trial: Trial) -> dict:
    """Run one trial; its result row (see results.py), status "ok" or "failed"."""
    started = time.perf_counter()
    row = trial.head()
    run_dir = Path(trial.runs_dir) / trial.variant / trial.scenario / f"seed{trial.seed:04d}"
    marker = running_marker(trial)
    marker.parent.mkdir(parents=True, exist_ok=True)
    marker.touch()  # tells the local engine which trials were running if this process dies
    try:
        row.update(_run(trial, run_dir))
        row["status"] = "ok"
    except BaseException as exc:  # noqa: BLE001 - a crashing trial is a failed row, never a lost suite
        if isinstance(exc, KeyboardInterrupt):
            raise
        row.update(status="failed", error=f"{type(exc).__name__}: {exc}", traceback=traceback.format_exc(limit=8))
    finally:
        marker.unlink(missing_ok=True)
    row["trial_wall_s"] = time.perf_counter() - started
    keep = trial.keep_run == "all" or (trial.keep_run == "failed" and not row.get("success"))
    if keep and run_dir.exists():
        row["run_dir"] = str(run_dir)
    else:
        shutil.rmtree(run_dir, ignore_errors=True)
    return row


def running_marker(trial: Trial) -> Path:
    return Path(trial.runs_dir) / ".running" / trial.key.replace("/", "__")


def _load(trial: Trial, overrides: list[str]):
    from ..config import validate_pipeline
    from ..config.yaml_positions import parse_yaml
    return validate_pipeline(parse_yaml(trial.pipeline_text, trial.pipeline_name), _host(), overrides)


def _run(trial: Trial, run_dir: Path) -> dict:
    from ..runtime.recorder import read_commands, read_steps
    from ..runtime.runner import run_pipeline
    overrides = [*trial.overrides, f"schedule.seed={trial.seed}", "record.plots=false", "record.progress=false",
                 f"record.dir={run_dir.parent}", f"record.name={run_dir.name}"]
    if trial.keep_run == "none":  # nobody reads the run directory: its rows need not be serialised
        overrides.append("record.rows=memory")
    start = None
    if trial.random_start is not None:
        base = _load(trial, overrides)
        # load_suite checked that the arm class provides RandomStarts
        arm = typing.cast(RandomStarts, base.stage_classes["arm"])
        distribution = arm.StartDistribution.model_validate(trial.random_start)
        start = arm.random_start(base.stage_configs, np.asarray(base.config.task.desired.from_joints),
                                 np.random.default_rng(trial.seed), distribution)
        overrides.append(f"task.start.joints={[float(v) for v in start]}")
    shutil.rmtree(run_dir, ignore_errors=True)  # a trial interrupted earlier left a partial directory
    pipeline = _load(trial, overrides)
    result = run_pipeline(pipeline, progress_stream=None)
    # interrupted, not finished: must not be stored as a result
    if result.exit_code in (ExitCode.INTERRUPTED, ExitCode.TERMINATED):
        raise KeyboardInterrupt(result.summary["end_reason"])
    summary = result.summary
    if result.steps is not None:
        rows, commands = result.steps, result.commands
    else:
        rows, commands = read_steps(result.run_dir), read_commands(result.run_dir)
    goal_file = Path(result.run_dir) / "goal.json"
    goal = json.loads(goal_file.read_text()) if goal_file.exists() else {}
    return {**metrics(summary, rows, pipeline.config.task.tolerance_px, commands),
            **excursion_metrics(rows, goal, summary), "start_joints": start}


def metrics(summary: dict, rows: list[dict], tolerance_px: float, commands: list[dict] | None = None) -> dict:
    """The numbers a report needs from one run (summary.json and steps.jsonl)."""
    true_error = summary.get("final_true_error_px")
    converged = bool(summary["converged"])
    success = converged and (true_error is None or true_error < tolerance_px)
    j_error = np.array([r["truth"]["J_hat_error"] for r in rows
                        if (r.get("truth") or {}).get("J_hat_error") is not None])
    j_error = j_error[np.isfinite(j_error)]  # rows kept in memory hold NaN where steps.jsonl holds null
    per_step = summary.get("wall_ms_per_control_step") or {}
    path = None
    if j_error.size:
        path = [float(j_error[min(j_error.size - 1, round(f * (j_error.size - 1)))]) for f in PATH_FRACTIONS]
    return {
        "converged": converged, "success": success, "exit_code": summary["exit_code"],
        "end_reason": summary["end_reason"], "steps": summary["steps"],
        "time_to_converge_s": summary.get("time_to_converge_s"), "sim_time_s": summary.get("sim_time_s"),
        "goal_probe_time_s": summary.get("goal_probe_time_s"),
        "final_error_px": summary.get("final_error_px"), "final_true_error_px": true_error,
        "reprobes": len(summary.get("reprobes") or []), "faults_injected": summary.get("faults_injected", 0),
        "camera_faults_injected": summary.get("camera_faults_injected") or {},
        "J_hat_error_median": float(np.median(j_error)) if j_error.size else None,
        "J_hat_error_max": float(np.max(j_error)) if j_error.size else None,
        "J_hat_error_path": path,
        "compute_ms": per_step.get("estimator", 0.0) + per_step.get("controller", 0.0),
        "wall_time_s": summary.get("wall_time_s"),
        **safety_metrics(summary, rows, commands),
    }


RAMPED_CAUSES = ("control", "probe", "brake", "unwind")  # commands the guard ramps; the others are stops, sent at once


def safety_metrics(summary: dict, rows: list[dict], commands: list[dict] | None = None) -> dict:
    """How the run ended and what the arm was commanded, against the limits the run enforced
    (summary["safety_limits"]): a clean end (converged, not converged or aborted for a known
    reason, and the stop command reached the arm), record lines lost (steps counted but not
    readable), and the largest excess over each limit (0 when it held). Acceleration counts the
    change between consecutive commands the arm received (commands.jsonl: every command, probes,
    stops and watchdog zeros included) into each one that is not a stop; for a record without
    commands.jsonl, between consecutive recorded steps that are not stops for safety and not
    across a re-probe. A value that was not finite (null in the record: a reading the arm could
    not give) is left out of its maximum, so the rest of the run still counts."""
    limits = summary.get("safety_limits")
    clean = (summary["exit_code"] in (ExitCode.OK, ExitCode.NOT_CONVERGED, ExitCode.ABORTED)
             and not summary.get("stop_failures"))
    out = {"ended_clean": bool(clean), "record_lines_lost": max(0, summary["steps"] - len(rows)),
           "velocity_excess": None, "acceleration_excess": None, "position_excess": None}
    if not limits or not rows:
        return out
    u = np.array([r["u"] for r in rows], float)
    q = np.array([r["q"] for r in rows], float)
    position = np.array(limits["position_rad"], float)  # JSON null for an unbounded joint
    position = np.where(np.isnan(position), [-np.inf, np.inf], position)
    out["velocity_excess"] = _largest_excess(np.abs(u) - np.asarray(limits["velocity_rad_s"]))
    out["position_excess"] = _largest_excess(np.maximum(position[:, 0] - q, q - position[:, 1]))
    a_max = limits.get("max_acceleration_rad_s2")
    if commands:
        sent = np.array([c["u"] for c in commands], float)
        out["velocity_excess"] = max(out["velocity_excess"],
                                     _largest_excess(np.abs(sent) - np.asarray(limits["velocity_rad_s"])))
        if a_max is not None:
            ramped = [k for k in range(1, len(commands)) if commands[k]["cause"] in RAMPED_CAUSES]
            jumps = np.abs(sent[ramped] - sent[[k - 1 for k in ramped]])
            out["acceleration_excess"] = _largest_excess(jumps - a_max * limits["control_period_s"])
    elif a_max is not None and len(rows) > 1:
        reprobed = {r["step"] for r in summary.get("reprobes") or []}
        ramped = [k for k in range(1, len(rows)) if rows[k]["zero_reason"] is None
                  and rows[k - 1]["step"] not in reprobed]
        jumps = np.abs(u[ramped] - u[[k - 1 for k in ramped]])
        out["acceleration_excess"] = _largest_excess(jumps - a_max * limits["control_period_s"])
    return out


def _largest_excess(excess: np.ndarray) -> float:
    """The largest of the finite values of `excess`, 0 when none is positive."""
    return float(np.max(excess, initial=0.0, where=np.isfinite(excess)))

