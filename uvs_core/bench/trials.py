"""One trial: a (variant, scenario, seed) of a suite, run as a worker process (or a Ray task)
runs it. `run_trial` never raises for a failing trial: the error becomes a failed row."""

from __future__ import annotations

import shutil
import time
import traceback
import hashlib
import json
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from .suite import LoadedSuite, RandomStart

# J_hat error along the path is kept at these fractions of a run's control steps (0 = first step)
PATH_FRACTIONS = np.linspace(0.0, 1.0, 21)


@dataclass(frozen=True)
class Trial:
    """Everything a worker needs; plain data, so it pickles to processes and Ray tasks."""

    suite: str
    variant: str
    scenario: str
    seed: int
    pipeline: str
    overrides: tuple[str, ...]
    random_start: dict | None
    runs_dir: str
    keep_run: str
    code: str = ""  # code_digest() of the uvs that made the trial list

    @property
    def key(self) -> str:
        return f"{self.variant}/{self.scenario}/{self.seed}"

    def spec(self) -> str:
        """A digest of what determines the trial's outcome: a stored result with another spec is
        stale (the suite, the pipeline or uvs's code changed) and is run again."""
        text = Path(self.pipeline).read_text() if Path(self.pipeline).exists() else ""
        fields = {k: v for k, v in asdict(self).items() if k not in ("runs_dir", "keep_run")}
        return hashlib.sha256(json.dumps([text, fields], sort_keys=True).encode()).hexdigest()[:16]


def code_digest() -> str:
    """A digest of uvs's own source (uvs_core and the built-in plugins): results of other code are
    not results of this code, so a rerun after a change runs the trials again."""
    import uvs_core
    import uvs_plugins
    digest = hashlib.sha256()
    for package in (uvs_core, uvs_plugins):
        root = Path(package.__file__).parent
        for path in sorted(root.rglob("*.py")):
            digest.update(str(path.relative_to(root)).encode() + path.read_bytes())
    return digest.hexdigest()[:12]


def expand(loaded: LoadedSuite, runs_dir: Path) -> list[Trial]:
    """Every (variant, scenario, seed) of the suite, scenario by scenario (so a partial run
    already has every variant of the first scenarios)."""
    suite, trials, code = loaded.suite, [], code_digest()
    for scenario in suite.scenarios:
        count = scenario.trials or suite.trials
        for seed in range(suite.first_seed, suite.first_seed + count):
            for variant in suite.variants:
                if scenario.variants is not None and variant.name not in scenario.variants:
                    continue
                random = scenario.start.random if isinstance(scenario.start, RandomStart) else None
                trials.append(Trial(suite.name, variant.name, scenario.name, seed, str(loaded.pipeline_path(variant)),
                                    (*suite.set, *variant.set, *scenario.set), random, str(runs_dir), suite.keep_runs,
                                    code))
    return trials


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
    row = {"key": trial.key, "spec": trial.spec(), "suite": trial.suite, "variant": trial.variant,
           "scenario": trial.scenario, "seed": trial.seed}
    run_dir = Path(trial.runs_dir) / trial.variant / trial.scenario / f"seed{trial.seed:04d}"
    try:
        row.update(_run(trial, run_dir))
        row["status"] = "ok"
    except BaseException as exc:  # noqa: BLE001 - a crashing trial is a failed row, never a lost suite
        if isinstance(exc, KeyboardInterrupt):
            raise
        row.update(status="failed", error=f"{type(exc).__name__}: {exc}", traceback=traceback.format_exc(limit=8))
    row["trial_wall_s"] = time.perf_counter() - started
    keep = trial.keep_run == "all" or (trial.keep_run == "failed" and not row.get("success"))
    if keep and run_dir.exists():
        row["run_dir"] = str(run_dir)
    else:
        shutil.rmtree(run_dir, ignore_errors=True)
    return row


def _run(trial: Trial, run_dir: Path) -> dict:
    from ..config import load_pipeline
    from ..runtime.record import read_steps
    from ..runtime.runner import run_pipeline
    host = _host()
    overrides = [*trial.overrides, f"schedule.seed={trial.seed}", "record.plots=false", "record.progress=false",
                 f"record.dir={run_dir.parent}", f"record.name={run_dir.name}"]
    start = None
    if trial.random_start is not None:
        base = load_pipeline(trial.pipeline, host, overrides)
        arm = base.stage_classes["arm"]
        distribution = arm.StartDistribution.model_validate(trial.random_start)
        start = arm.random_start(base.stage_configs, np.asarray(base.config.task.desired.from_joints),
                                 np.random.default_rng(trial.seed), distribution)
        overrides.append(f"task.start.joints={[float(v) for v in start]}")
    shutil.rmtree(run_dir, ignore_errors=True)  # a trial interrupted earlier left a partial directory
    pipeline = load_pipeline(trial.pipeline, host, overrides)
    result = run_pipeline(pipeline, progress_stream=None)
    if result.exit_code in (130, 143):  # interrupted, not finished: must not be stored as a result
        raise KeyboardInterrupt(result.summary["end_reason"])
    summary = result.summary
    rows = read_steps(result.run_dir)
    return {**metrics(summary, rows, pipeline.config.task.tolerance_px), "start_joints": start}


def metrics(summary: dict, rows: list[dict], tolerance_px: float) -> dict:
    """The numbers a report needs from one run (summary.json and steps.jsonl)."""
    true_error = summary.get("final_true_error_px")
    converged = bool(summary["converged"])
    success = converged and (true_error is None or true_error < tolerance_px)
    j_error = np.array([r["truth"]["J_hat_error"] for r in rows if (r.get("truth") or {}).get("J_hat_error") is not None])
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
        "J_hat_error_median": float(np.median(j_error)) if j_error.size else None,
        "J_hat_error_max": float(np.max(j_error)) if j_error.size else None,
        "J_hat_error_path": path,
        "compute_ms": per_step.get("estimator", 0.0) + per_step.get("controller", 0.0),
        "wall_time_s": summary.get("wall_time_s"),
    }

