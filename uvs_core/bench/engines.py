"""Who runs the trials: a pool of local worker processes (default) or Ray tasks on an existing
cluster (or a local Ray instance). Both hand every finished row to `on_row` as it arrives; the
distribution itself is the pool's or Ray's (no scheduler of our own)."""

from __future__ import annotations

import multiprocessing
import time
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Callable

from ..errors import DependencyNotInstalled
from .trials import Trial, run_trial

OnRow = Callable[[dict], None]


def crashed_row(trial: Trial, error: str) -> dict:
    return {"key": trial.key, "spec": trial.spec(), "suite": trial.suite, "variant": trial.variant,
            "scenario": trial.scenario, "seed": trial.seed, "status": "failed", "error": error}


def run_local(trials: list[Trial], jobs: int, on_row: OnRow) -> None:
    """Worker processes (spawned: no state shared with this process). A worker that dies (a
    segfault in a simulator) breaks the pool: its trials are retried once in a fresh pool, and a
    trial that breaks it twice becomes a failed row."""
    attempts: dict[str, int] = {}
    pending = list(trials)
    while pending:
        pending = _run_pool(pending, jobs, on_row, attempts)


def _run_pool(trials: list[Trial], jobs: int, on_row: OnRow, attempts: dict[str, int]) -> list[Trial]:
    retry = []
    context = multiprocessing.get_context("spawn")
    pool = ProcessPoolExecutor(max_workers=jobs, mp_context=context)
    try:
        futures = {pool.submit(run_trial, trial): trial for trial in trials}
        while futures:
            done, _ = wait(futures, return_when=FIRST_COMPLETED)
            for future in done:
                trial = futures.pop(future)
                try:
                    on_row(future.result())
                except BrokenProcessPool:
                    attempts[trial.key] = attempts.get(trial.key, 0) + 1
                    if attempts[trial.key] >= 2:
                        on_row(crashed_row(trial, "the worker process died twice running this trial"))
                    else:
                        retry.append(trial)
    except KeyboardInterrupt:
        # Ctrl-C reaches the workers too (one process group); a signal sent to this process alone
        # would leave them running their trials: stop them, their rows are not wanted any more.
        for process in list(getattr(pool, "_processes", {}).values()):
            process.terminate()
        raise
    finally:
        pool.shutdown(wait=True, cancel_futures=True)
    return retry


def run_ray(trials: list[Trial], jobs: int, on_row: OnRow, address: str | None) -> dict:
    """Ray tasks, one CPU each, on the cluster at `address` (None: a local instance with `jobs`
    CPUs). The cluster's workers need uvs installed. Returns {"startup_s": ...}."""
    try:
        import ray
    except ImportError:
        raise DependencyNotInstalled("--engine ray needs Ray: pip install 'uvs[ray]' (or pip install ray)") from None
    started = time.perf_counter()
    if address:
        ray.init(address=address, ignore_reinit_error=True, log_to_driver=False)
    else:
        ray.init(num_cpus=jobs, ignore_reinit_error=True, include_dashboard=False, log_to_driver=False)
    startup_s = time.perf_counter() - started
    remote = ray.remote(num_cpus=1, max_retries=1)(run_trial)
    refs = {remote.remote(trial): trial for trial in trials}
    try:
        while refs:
            done, _ = ray.wait(list(refs), num_returns=1)
            for ref in done:
                trial = refs.pop(ref)
                try:
                    on_row(ray.get(ref))
                except ray.exceptions.RayError as exc:  # the task's worker died, or Ray lost it
                    on_row(crashed_row(trial, f"Ray: {type(exc).__name__}: {exc}"))
    finally:
        for ref in refs:
            ray.cancel(ref, force=True)
        ray.shutdown()
    return {"startup_s": startup_s}
