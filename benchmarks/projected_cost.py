"""Where a projected trial's CPU time goes: one fast-pipeline trial on the projection backend
(wide seed 0, no run directory kept), its time split by the parts of a step.

    .venv/bin/python benchmarks/projected_cost.py [--seed 0] [--repeats 5]

Writes benchmarks/results/projected_cost.json. The split is sampled, not traced: every
millisecond of CPU time (ITIMER_PROF) the stack is looked at and the sample counted for each part
whose function is on it. A tracing profiler (cProfile) costs per Python call and so inflates the
parts made of many small calls (it ran the trial ~16x slower); sampling leaves the trial at
about its unprofiled cost. `cpu_s_unprofiled` is the trial's cost with no sampler.
"""

from __future__ import annotations

import argparse
import collections
import dataclasses
import signal
import tempfile
import time
from pathlib import Path

from results_file import write_results

from uvs_core.bench.suite import load_suite
from uvs_core.bench.trials import expand, run_trial
from uvs_core.host import PluginHost

SUITE = Path(__file__).resolve().parent / "suites" / "agreement.yaml"
# (part, the file and function whose time on the stack it is), the parts of a step (docs/architecture.md)
PARTS = [("camera (projection, error model)", "camera.py", "read"),
         ("arm drives (10 physics steps)", "arm.py", "advance"),
         ("record: the row (with ground truth) and its serialisation", "step_rows.py", "record"),
         ("features + sampler", "sampler.py", "sample"),
         ("estimator", "estimator_feed.py", "offer"),
         ("controller + guard", "servo_run.py", "command"),
         ("reading the record back", "recorder.py", "read_steps")]
GROUND_TRUTH = ("of the record: ground truth", "world.py", "ground_truth")
SAMPLE_PERIOD_S = 0.001


class StackSampler:
    """Counts, every SAMPLE_PERIOD_S of CPU time, the (file, function) pairs on the main thread's stack."""

    def __init__(self):
        self.on_stack: collections.Counter = collections.Counter()

    def _sample(self, _signum, frame) -> None:
        seen = set()
        while frame is not None:
            code = frame.f_code
            seen.add((Path(code.co_filename).name, code.co_name))
            frame = frame.f_back
        self.on_stack.update(seen)

    def run(self, function, *args):
        previous = signal.signal(signal.SIGPROF, self._sample)
        signal.setitimer(signal.ITIMER_PROF, SAMPLE_PERIOD_S, SAMPLE_PERIOD_S)
        try:
            return function(*args)
        finally:
            signal.setitimer(signal.ITIMER_PROF, 0, 0)
            signal.signal(signal.SIGPROF, previous)

    def share(self, file: str, function: str) -> float:
        """The fraction of the samples within run_trial that had `function` of `file` on the stack."""
        return self.on_stack[(file, function)] / self.on_stack[("trials.py", "run_trial")]


def split_of(trial, repeats: int) -> dict:
    run_trial(trial)  # imports, caches
    started = time.process_time()
    row = run_trial(trial)
    unprofiled = time.process_time() - started
    sampler = StackSampler()
    for _ in range(repeats):
        sampler.run(run_trial, trial)
    share = {name: sampler.share(file, function) for name, file, function in PARTS}
    share["the rest (loop, judge, session, probes)"] = 1.0 - sum(share.values())
    share[GROUND_TRUTH[0]] = sampler.share(*GROUND_TRUTH[1:])
    per_1000 = 1000 * unprofiled / row["steps"]
    return {"steps": row["steps"], "cpu_s_unprofiled": unprofiled, "cpu_s_per_1000_steps": per_1000,
            "samples": sampler.on_stack[("trials.py", "run_trial")], "share": share,
            "us_per_step": {name: value * per_1000 * 1000 for name, value in share.items()}}


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--repeats", type=int, default=5, help="sampled runs of the trial (more: a finer split)")
    args = parser.parse_args()
    loaded = load_suite(SUITE, PluginHost())
    loaded.suite = loaded.suite.model_copy(update={"world": "projected", "trials": args.seed + 1})
    with tempfile.TemporaryDirectory() as runs:
        trial = next(t for t in expand(loaded, Path(runs)) if t.variant == "fast" and t.seed == args.seed)
        split = {}
        for keep in ("none", "failed"):  # rows in memory; rows to steps.jsonl (the run directory kept if failed)
            split[keep] = split_of(dataclasses.replace(trial, keep_run=keep), args.repeats)
            print(keep, f"{split[keep]['cpu_s_unprofiled']:.2f} s for {split[keep]['steps']} steps")
            for name, share in split[keep]["share"].items():
                print(f"  {name:58s} {share:6.1%}  {split[keep]['us_per_step'][name]:6.0f} us/step")
    write_results("projected_cost", split, note="one fast trial, wide seed 0, projection backend; shares of its "
                  "CPU time sampled every 1 ms of CPU time (the parts overlap where one calls another: "
                  "ground truth is part of the record)")


if __name__ == "__main__":
    main()
