"""The projection backend against the renderer: the same suite trials (variant, scenario, seed)
on both worlds, compared per variant (benchmarks/agreement.py, tests/test_agreement.py).

Per variant: successes on each world, the paired median of the relative difference in time to
converge (seeds both worlds converged on), the relative difference of the median J_hat error,
and the CPU seconds per trial of each world (trials per core-hour)."""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path

import numpy as np

from ..host import PluginHost
from .suite import load_suite
from .trials import Trial, expand, run_trial

WORLDS = ("rendered", "projected")
# the tolerances: successes within 2 trials (of 50), paired median time within 3 %,
# median J_hat error within 10 % relative
TOLERANCE = {"success_difference": 2, "time_relative": 0.03, "J_hat_error_relative": 0.10}


def world_trials(suite_path: Path, host: PluginHost, world: str, seeds: int, variants: list[str] | None,
                 runs_dir: Path) -> list[Trial]:
    loaded = load_suite(suite_path, host)
    loaded.suite = loaded.suite.model_copy(update={"world": world, "trials": seeds})
    trials = expand(loaded, runs_dir / world)
    return [dataclasses.replace(t, keep_run="none") for t in trials if variants is None or t.variant in variants]


def run_worlds(suite_path: Path, host: PluginHost, seeds: int, variants: list[str] | None,
               runs_dir: Path) -> dict[str, list[dict]]:
    """Rows of every trial on both worlds, each with its CPU seconds (this process, one core)."""
    rows: dict[str, list[dict]] = {}
    for world in WORLDS:
        rows[world] = []
        for trial in world_trials(suite_path, host, world, seeds, variants, runs_dir):
            started = time.process_time()
            row = run_trial(trial)
            row["cpu_s"] = time.process_time() - started
            rows[world].append(row)
    return rows


def _relative(a: float | None, b: float | None) -> float | None:
    if a is None or b is None or b == 0:
        return None
    return float(a / b - 1.0)


def compare(rows: dict[str, list[dict]]) -> dict[str, dict]:
    """Per variant: the numbers of each world, their differences and whether they agree."""
    table = {}
    for variant in dict.fromkeys(row["variant"] for row in rows["rendered"]):
        by_world = {world: {(r["scenario"], r["seed"]): r for r in rows[world] if r["variant"] == variant}
                    for world in WORLDS}
        keys = sorted(set(by_world["rendered"]) & set(by_world["projected"]))
        out: dict = {"trials": len(keys)}
        for world in WORLDS:
            picked = [by_world[world][k] for k in keys]
            j = [r["J_hat_error_median"] for r in picked if r.get("J_hat_error_median") is not None]
            times = [r["time_to_converge_s"] for r in picked if r.get("success")]
            cpu = float(np.mean([r["cpu_s"] for r in picked])) if picked and "cpu_s" in picked[0] else None
            out[world] = {"successes": sum(bool(r.get("success")) for r in picked),
                          "median_time_s": float(np.median(times)) if times else None,
                          "median_J_hat_error": float(np.median(j)) if j else None,
                          "cpu_s_per_trial": cpu, "trials_per_core_hour": 3600.0 / cpu if cpu else None,
                          "failed": [k[1] for k in keys if not by_world[world][k].get("success")]}
        both = [k for k in keys if by_world["rendered"][k].get("success") and by_world["projected"][k].get("success")]
        paired = [by_world["projected"][k]["time_to_converge_s"] / by_world["rendered"][k]["time_to_converge_s"] - 1
                  for k in both]
        out["success_difference"] = out["projected"]["successes"] - out["rendered"]["successes"]
        out["paired_median_time_relative"] = float(np.median(paired)) if paired else None
        out["J_hat_error_relative"] = _relative(out["projected"]["median_J_hat_error"],
                                                out["rendered"]["median_J_hat_error"])
        out["agrees"] = agrees(out)
        cpu_r, cpu_p = out["rendered"]["cpu_s_per_trial"], out["projected"]["cpu_s_per_trial"]
        out["speedup"] = cpu_r / cpu_p if cpu_r and cpu_p else None
        table[variant] = out
    return table


def agrees(entry: dict, tolerance: dict = TOLERANCE) -> dict[str, bool]:
    time_rel, j_rel = entry["paired_median_time_relative"], entry["J_hat_error_relative"]
    return {"success": abs(entry["success_difference"]) <= tolerance["success_difference"],
            "time": time_rel is None or abs(time_rel) <= tolerance["time_relative"],
            "J_hat_error": j_rel is None or abs(j_rel) <= tolerance["J_hat_error_relative"]}
