"""The study: Optuna asks for a parameter set, the suite's trials of the tuned variant run with
it (bench engines, rows in memory), the score goes back; the study lives in Optuna's SQLite
storage, so a rerun continues it. Then the best set becomes a pipeline file, and the untuned
and the tuned pipeline run on held-out seeds of the confirming world."""

from __future__ import annotations

import dataclasses
import json
import sys
import time
from pathlib import Path
from typing import Any, Callable

import numpy as np
import yaml

from ..bench.command import BenchProgress
from ..bench.engines import run_local, run_ray
from ..bench.suite import LoadedSuite, Variant, load_suite
from ..bench.trials import Trial, expand, run_trial
from ..config.load import ValidatedPipeline, load_pipeline
from ..errors import ConfigError, DependencyNotInstalled
from ..host import PluginHost
from ..runtime.recorder import to_jsonable
from .space import check_space, current_value, overrides, within
from .spec import Choice, IntRange, LoadedTune, LogRange, Objective

RunTrials = Callable[..., list[dict]]  # (trials, on_row=None) -> rows


def import_optuna():
    try:
        import optuna
    except ImportError:
        raise DependencyNotInstalled("uvs tune needs Optuna: pip install 'uvs-servo[tune]' "
                                     "(in the uvs checkout: pip install -e '.[tune]')") from None
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    return optuna


def trial_runner(engine: str, jobs: int, address: str | None = None) -> RunTrials:
    """Rows of trials on the bench's engines; one job on the local engine runs in this process
    (no worker start-up per parameter set). `on_row` hears of each row as it comes."""
    def run(trials: list[Trial], on_row: Callable[[dict], None] | None = None) -> list[dict]:
        rows: list[dict] = []

        def keep(row: dict) -> None:
            rows.append(row)
            if on_row is not None:
                on_row(row)
        if engine == "ray":
            run_ray(trials, jobs, keep, address)
        elif jobs == 1:
            for trial in trials:
                keep(run_trial(trial))
        else:
            run_local(trials, jobs, keep)
        return rows
    return run


def score(rows: list[dict], objective: Objective, failure_time_s: float) -> tuple[float, dict]:
    """The objective (lower is better) and what it was made of. A failed trial counts as
    failure_time_s; a set below objective.success_at_least scores above failure_time_s, worse
    than any set that reaches it."""
    success = np.array([bool(row.get("success")) for row in rows])
    times = np.array([row["time_to_converge_s"] if ok and row.get("time_to_converge_s") is not None
                      else failure_time_s for row, ok in zip(rows, success, strict=True)])
    rate = float(success.mean()) if len(rows) else 0.0
    median = float(np.median(times)) if len(rows) else failure_time_s
    value = median if rate >= objective.success_at_least else failure_time_s * (2.0 - rate)
    j_error = [row["J_hat_error_median"] for row in rows if row.get("J_hat_error_median") is not None]
    return value, {"trials": len(rows), "success_rate": rate, "median_time_s": median,
                   "median_J_hat_error": float(np.median(j_error)) if j_error else None,
                   "reprobes": int(sum(row.get("reprobes") or 0 for row in rows)),
                   "velocity_excess": _largest(rows, "velocity_excess"),
                   "acceleration_excess": _largest(rows, "acceleration_excess"),
                   "failed": sorted(row["key"] for row, ok in zip(rows, success, strict=True) if not ok)}


def _largest(rows: list[dict], key: str) -> float | None:
    values = [row[key] for row in rows if row.get(key) is not None]
    return float(max(values)) if values else None


class Study:
    """A tune file against its suite: the trials that score one parameter set."""

    def __init__(self, tune: LoadedTune, host: PluginHost, out: Path):
        self.tune, self.host, self.out = tune, host, out
        self.loaded = load_suite(tune.suite_path, host)
        self.variant = self._variant()
        self.base = self._pipeline()
        check_space(tune, self.loaded.pipeline_path(self.variant), list(self._scenario_overrides()), host)
        task, schedule = self.base.config.task, self.base.config.schedule
        self.failure_time_s = task.max_steps * schedule.control_period_s
        self.trials = self._trials(self.loaded)

    def _variant(self) -> Variant:
        variants = self.loaded.suite.variants
        wanted = self.tune.spec.variant
        if wanted is None:
            return variants[0]
        for variant in variants:
            if variant.name == wanted:
                return variant
        raise ConfigError.at("variant", f"suite {self.loaded.suite.name!r} has no variant {wanted!r}; variants: "
                             + ", ".join(v.name for v in variants), self.tune.where("variant"))

    def _scenario_overrides(self) -> tuple[str, ...]:
        scenario = next(s for s in self.loaded.suite.scenarios if self.loaded.runs(self.variant, s))
        return self.loaded.overrides(self.variant, scenario)

    def _pipeline(self) -> ValidatedPipeline:
        return load_pipeline(self.loaded.pipeline_path(self.variant), self.host, list(self._scenario_overrides()))

    def _trials(self, loaded: LoadedSuite) -> list[Trial]:
        runs = self.out / f"{self.tune.spec.name}-runs"
        return [dataclasses.replace(trial, keep_run="none") for trial in expand(loaded, runs)
                if trial.variant == self.variant.name]

    def with_params(self, trials: list[Trial], params: dict[str, Any]) -> list[Trial]:
        return [dataclasses.replace(trial, overrides=(*trial.overrides, *overrides(params))) for trial in trials]

    def defaults(self) -> dict[str, Any]:
        """The untuned pipeline's values of the keys in the space that lie in their ranges."""
        values = {key: current_value(self.base, key) for key in self.tune.spec.space}
        return {key: value for key, value in values.items() if within(value, self.tune.spec.space[key])}

    # ----- the search ------------------------------------------------------------------------------
    def optimize(self, run: RunTrials, total: int, log=sys.stderr) -> Any:
        optuna = import_optuna()
        spec = self.tune.spec
        self.out.mkdir(parents=True, exist_ok=True)
        study = optuna.create_study(study_name=spec.name, storage=f"sqlite:///{self.storage}", load_if_exists=True,
                                    direction="minimize", sampler=optuna.samplers.TPESampler(seed=spec.seed))
        defaults = self.defaults()
        if not study.trials and defaults.keys() == spec.space.keys():
            study.enqueue_trial(defaults)  # trial 0: the pipeline as it is, the baseline
        complete = optuna.trial.TrialState.COMPLETE
        done = sum(trial.state == complete for trial in study.trials)
        print(f"uvs tune: {spec.name}: {done} of {total} trials in {self.storage}, {len(self.trials)} suite trials "
              "each", file=log)
        for number in range(done, total):
            trial = study.ask()
            params = {key: suggest(trial, key, value_range) for key, value_range in spec.space.items()}
            started = time.perf_counter()
            value, info = score(run(self.with_params(self.trials, params)), spec.objective, self.failure_time_s)
            for key, item in {**info, "wall_s": time.perf_counter() - started}.items():
                trial.set_user_attr(key, item)
            study.tell(trial, value)
            print(f"  trial {number}: {value:.2f} (success {info['success_rate']:.0%}, median "
                  f"{info['median_time_s']:.2f} s) {params}", file=log)
        return study

    @property
    def storage(self) -> Path:
        return (self.out / f"{self.tune.spec.name}.db").resolve()

    # ----- the result ------------------------------------------------------------------------------
    def write_pipeline(self, params: dict[str, Any], path: Path, note: str) -> Path:
        """The tuned variant's pipeline (its file with the variant's overrides and `params`, not
        the suite's or the scenarios') as a pipeline file, checked by loading it."""
        pipeline = load_pipeline(self.loaded.pipeline_path(self.variant), self.host,
                                 [*self.variant.set, *overrides(params)])
        data = to_jsonable(pipeline.config.model_dump(exclude_defaults=True))
        lines = [f"# {note}", *(f"#   {line}" for line in overrides(params)), ""]
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text("\n".join(lines) + yaml.safe_dump(data, sort_keys=False))
        load_pipeline(path, self.host)
        return path

    def confirm(self, run: RunTrials, best: dict[str, Any], log=sys.stderr) -> dict:
        """The untuned and the tuned parameters on the held-out seeds of the confirming world; with
        several scenarios, each one's numbers too (`scenarios`)."""
        confirm = self.tune.spec.confirm
        assert confirm is not None
        scenarios = [scenario.model_copy(update={"trials": min(scenario.trials or confirm.trials, confirm.trials)})
                     for scenario in self.loaded.suite.scenarios]
        suite = self.loaded.suite.model_copy(update={"world": confirm.world, "first_seed": confirm.first_seed,
                                                     "trials": confirm.trials, "scenarios": scenarios})
        loaded = LoadedSuite(suite, self.loaded.path)
        for scenario in suite.scenarios:
            if loaded.runs(self.variant, scenario):
                loaded.pipelines[(self.variant.name, scenario.name)] = load_pipeline(
                    loaded.pipeline_path(self.variant), self.host, list(loaded.overrides(self.variant, scenario)))
        held_out = self._trials(loaded)
        scenario_names = list(dict.fromkeys(trial.scenario for trial in held_out))
        result = {"world": confirm.world, "seeds": [confirm.first_seed, confirm.first_seed + confirm.trials - 1]}
        for name, params in (("default", {}), ("tuned", best)):  # default: the pipeline as it is
            # uvs bench's progress line: a rendered confirmation takes long
            print(f"uvs tune: held-out {confirm.world} seeds, the {name} pipeline: {len(held_out)} trials", file=log)
            progress = BenchProgress(len(held_out), log)
            rows = run(self.with_params(held_out, params), progress.finished)
            progress.close()
            result[name] = {"params": params, **self._scored(rows)}
            if len(scenario_names) > 1:  # each start distribution's numbers, beside those of all the trials
                result[name]["scenarios"] = {scenario: self._scored(rows_of(scenario, rows))
                                             for scenario in scenario_names}
        return result

    def _scored(self, rows: list[dict]) -> dict:
        return score(rows, self.tune.spec.objective, self.failure_time_s)[1]


def rows_of(scenario: str, rows: list[dict]) -> list[dict]:
    return [row for row in rows if row["scenario"] == scenario]


def suggest(trial, key: str, value_range) -> Any:
    if isinstance(value_range, LogRange):
        return trial.suggest_float(key, *value_range.log, log=True)
    if isinstance(value_range, IntRange):
        return trial.suggest_int(key, *value_range.int)
    if isinstance(value_range, Choice):
        return trial.suggest_categorical(key, value_range.choice)
    return trial.suggest_float(key, *value_range)


def write_json(path: Path, data: dict) -> None:
    path.write_text(json.dumps(to_jsonable(data), indent=2) + "\n")
