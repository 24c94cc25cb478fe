"""Who runs the trials: a pool of local worker processes (default) or Ray tasks on an existing
cluster (or a local Ray instance). Both hand every finished row to `on_row` as it arrives; the
distribution itself is the pool's or Ray's (no scheduler of our own)."""

from __future__ import annotations

import multiprocessing
import time
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Callable

from ..errors import DependencyNotInstalled, UvsError
from .trials import Trial, run_trial, running_marker

OnRow = Callable[[dict], None]


def crashed_row(trial: Trial, error: str) -> dict:
    return {**trial.head(), "status": "failed", "error": error}


def run_local(trials: list[Trial], jobs: int, on_row: OnRow) -> None:
    """Worker processes (spawned: no state shared with this process). A worker that dies (a
    segfault in a simulator) breaks the pool and fails every trial in it: the trials that were
    running then (their markers, see trials.running_marker) are run again alone, each in a pool
    of its own, and one that kills its pool again becomes a failed row; the others are simply
    run again."""
    pending = list(trials)
    while pending:
        broken = _run_pool(pending, jobs, on_row)
        running = [t for t in broken if running_marker(t).exists()]
        for trial in running:
            running_marker(trial).unlink(missing_ok=True)
            if _run_pool([trial], 1, on_row):
                on_row(crashed_row(trial, "the worker process died running this trial (twice)"))
        pending = [t for t in broken if t not in running]


def _run_pool(trials: list[Trial], jobs: int, on_row: OnRow) -> list[Trial]:
    """Run `trials`; return those whose pool broke under them (not run to a row)."""
    broken = []
    context = multiprocessing.get_context("spawn")
    pool = ProcessPoolExecutor(max_workers=jobs, mp_context=context)
    try:
        futures = {pool.submit(run_trial, trial): trial for trial in trials}
        while futures:
            done, _ = wait(futures, return_when=FIRST_COMPLETED)
            for future in done:
                trial = futures.pop(future)
                try:
                    row = future.result()
                except BrokenProcessPool:
                    broken.append(trial)
                    continue
                on_row(row)
    except KeyboardInterrupt:
        # Ctrl-C reaches the workers too (one process group); a signal sent to this process alone
        # would leave them running their trials: stop them, their rows are not wanted any more.
        for process in list(getattr(pool, "_processes", {}).values()):
            process.terminate()
        raise
    finally:
        pool.shutdown(wait=True, cancel_futures=True)
    return broken


def run_ray(trials: list[Trial], jobs: int, on_row: OnRow, address: str | None) -> dict:
    """Ray tasks, one CPU each, on the cluster at `address` (None: a local instance with `jobs`
    CPUs). The cluster's workers need uvs (and the pipelines' plugins) installed; the pipelines
    travel with the trials. At most two tasks per cluster CPU are in flight (Ray queues the
    rest on the driver), so the driver's memory and its wait list stay small for any suite.
    Returns {"startup_s": ...}."""
    try:
        import ray
        import ray.exceptions
    except ImportError:
        raise DependencyNotInstalled("--engine ray needs Ray: pip install 'uvs-servo[ray]' "
                                     "(in the uvs checkout: pip install -e '.[ray]')") from None
    started = time.perf_counter()
    try:
        if address:
            ray.init(address=address, ignore_reinit_error=True, log_to_driver=False)
        else:
            ray.init(num_cpus=jobs, ignore_reinit_error=True, include_dashboard=False, log_to_driver=False)
    except Exception as exc:  # noqa: BLE001 - Ray raises many kinds; the message matters
        where = f"the cluster at --address {address}" if address else "a local Ray instance"
        raise UvsError(f"--engine ray: could not connect to {where}: {type(exc).__name__}: {exc}") from None
    startup_s = time.perf_counter() - started
    remote = ray.remote(num_cpus=1, max_retries=1)(run_trial)
    in_flight = max(2, 2 * int(ray.cluster_resources().get("CPU", jobs)))
    queue, refs = list(reversed(trials)), {}
    try:
        while queue or refs:
            while queue and len(refs) < in_flight:
                trial = queue.pop()
                refs[remote.remote(trial)] = trial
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
