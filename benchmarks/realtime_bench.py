"""Realtime schedule benchmarks, each against a baseline run side by side: controller timing at
50 Hz while the camera renders, the estimator's and controller's compute per step, how reliably
the paper scenario converges, and how much camera latency the loop tolerates.

    .venv/bin/python benchmarks/realtime_bench.py                 # everything (~15-20 min)
    .venv/bin/python benchmarks/realtime_bench.py --part timing   # compute + timing (~3 min)
    .venv/bin/python benchmarks/realtime_bench.py --part repeat --repeats 5
    .venv/bin/python benchmarks/realtime_bench.py --part latency --latencies 0,0.05,0.1

Each pipeline run is a `uvs run` subprocess on examples/four_dots.yaml with only
schedule.mode=realtime (plus the overrides named in each table); numbers come from its
summary.json. Timing runs stop after --timing-steps control steps (converged or not). The
latency sweep runs to the example's 0.1 px criterion, once with latency compensation (the
default) and once without (the paper's law on the features as seen), each series stopping at
its first failure; max_feature_age_s is raised to latency + 0.25 s so that it measures the
loop's tolerance, not the staleness guard.

--rate-factor 0.5 runs the simulation at half the wall clock (every period, latency and age
limit stays in sim seconds): as on a machine twice as fast.

Results are printed as tables, then again as markdown. The machine's load average is printed
with them: on 2 shared cores other processes change every number here.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from results_file import write_results

ROOT = Path(__file__).resolve().parent.parent
PAPER = ROOT / "examples" / "four_dots.yaml"
BASE = ["schedule.mode=realtime", "record.plots=false", "record.progress=false"]
FAST_PROBES = ["schedule.probe_duration_s=0.2"]  # same probe size, less time before servoing


def uvs_run(overrides: list[str], run_dir: Path, timeout_s: float = 600) -> dict:
    """Run the paper pipeline with overrides; return its summary (plus wall time of the process)."""
    args = [sys.executable, "-m", "uvs_core.cli", "run", str(PAPER)]
    for override in BASE + overrides + [f"record.dir={run_dir.parent}", f"record.name={run_dir.name}"]:
        args += ["--set", override]
    started = time.perf_counter()
    process = subprocess.run(args, capture_output=True, text=True, timeout=timeout_s, cwd=ROOT)
    summary_file = run_dir / "summary.json"
    if not summary_file.exists():
        raise RuntimeError(f"uvs run failed (exit {process.returncode}):\n{process.stderr[-2000:]}")
    summary = json.loads(summary_file.read_text())
    summary["process_wall_s"] = time.perf_counter() - started
    return summary


def load() -> str:
    return " ".join(f"{v:.2f}" for v in os.getloadavg())


# ----- compute per step, isolated -----------------------------------------------------------------
def isolated_compute(iterations: int = 1500) -> list[dict]:
    """The Kalman update and the proportional command alone, one thread, on paper-sized data
    (m = 8, n = 6), against the paper-form filter and numpy's pinv: back to back ("hot") and
    after a 20 ms busy gap, as once per control period in the loop ("cold": on this VM a call
    after any gap runs several times slower, caches being shared with other tenants)."""
    from uvs_core.records import ControlInput, Increment, JointState
    from uvs_core.testing.paper_kalman import paper_form_update  # Algorithm 1 over all m*n states
    from uvs_plugins.estimators import KalmanJacobian
    from uvs_plugins.proportional import Proportional

    rng = np.random.default_rng(0)
    estimator, controller = KalmanJacobian(), Proportional()
    J0 = rng.normal(0, 300, (8, 6))
    estimator.initialize(8, 6, [Increment.from_deltas(0.01 * np.eye(6)[i], J0[:, i] * 0.01) for i in range(6)])
    joints, limits = JointState(np.zeros(6), np.zeros(6), 0.0, 1), np.full(6, 3.15)
    x, P = estimator.x.copy(), estimator.P.copy()
    f, f_star = rng.normal(300, 50, 8), np.full(8, 300.0)

    ranges = np.tile([-np.pi, np.pi], (6, 1))

    def uvs_step(dq, df):
        estimate = estimator.update(Increment.from_deltas(dq, df))
        controller.command(ControlInput(f, f_star, estimate, joints, limits, ranges, 0.02))

    def baseline_step(dq, df):
        nonlocal x, P
        x, P = paper_form_update(x, P, dq, df, q_std=1.0, r_std=0.1)
        u = 0.5 * np.linalg.pinv(x.reshape(8, 6), rcond=1e-3) @ (f_star - f)
        np.clip(u, -limits, limits)

    rows = []
    for gap_s in (0.0, 0.02):
        times = {"uvs": [], "baseline": []}
        for _ in range(iterations if gap_s == 0 else iterations // 5):
            dq = rng.normal(0, 0.01, 6)
            df = J0 @ dq + rng.normal(0, 0.1, 8)
            for name, step in (("uvs", uvs_step), ("baseline", baseline_step)):
                end = time.perf_counter() + gap_s
                while time.perf_counter() < end:
                    pass
                started = time.perf_counter()
                step(dq, df)
                times[name].append(time.perf_counter() - started)
        p50 = {name: 1000 * np.percentile(t[20:], 50) for name, t in times.items()}
        p99 = {name: 1000 * np.percentile(t[20:], 99) for name, t in times.items()}
        rows.append({"calls": "back to back" if gap_s == 0 else "after a 20 ms gap",
                     "uvs KF + law p50/p99 ms": f"{p50['uvs']:.3f}/{p99['uvs']:.3f}",
                     "paper-form KF + pinv p50/p99 ms": f"{p50['baseline']:.3f}/{p99['baseline']:.3f}",
                     "speed-up (p50)": f"{p50['baseline'] / p50['uvs']:.1f}x"})
    return rows


# ----- timing in the pipeline -----------------------------------------------------------------------
TIMING_CASES = [  # the default, then the baselines it improves on
    ("uvs default: render in a child process, SCHED_FIFO controller + arm", []),
    ("baseline: render in a child process, normal priority", ["schedule.os_priority=false"]),
    ("baseline: render in the run's own process (holds the GIL)", ["camera.render_process=never"]),
]


def timing_row(name: str, summary: dict) -> dict:
    timing = summary["schedule_timing"]
    threads = timing["threads"]
    c, e, f = threads["controller"], threads["estimator"], threads["features"]
    return {
        "case": name,
        "steps": summary["steps"],
        "ctrl period p50/p99/max ms": f"{c['achieved_period_ms']['p50']:.2f}/{c['achieved_period_ms']['p99']:.2f}/"
                                       f"{c['achieved_period_ms']['max']:.1f}",
        "ctrl jitter p99 ms": f"{c['jitter_p99_ms']:.2f}",
        "ctrl misses": f"{c['deadline_misses']}/{c['ticks']}",
        "ctrl compute p50/p99 ms": f"{c['compute_ms']['p50']:.3f}/{c['compute_ms']['p99']:.3f}",
        "est compute p50/p99 ms": f"{e['compute_ms']['p50']:.3f}/{e['compute_ms']['p99']:.3f}",
        "frame period p50/p99 ms": f"{f['achieved_period_ms']['p50']:.0f}/{f['achieved_period_ms']['p99']:.0f}",
        "feature latency p50/p99 ms": (f"{timing['feature_latency_ms']['p50']:.0f}/"
                                       f"{timing['feature_latency_ms']['p99']:.0f}"),
    }


def fake_world_summary(work: Path, steps: int) -> dict:
    """The same threads and stages (Kalman, proportional) on uvs_core.testing.kinematic_world,
    whose 8 ms 'render' sleeps without the GIL: what the schedule itself achieves."""
    from uvs_core.host import PluginHost
    from uvs_core.runtime.runner import run_pipeline
    from uvs_core.testing import kinematic_world

    host = PluginHost(discover="builtin", disabled=set())
    host.register(kinematic_world, "kinematic_world")
    pipeline = kinematic_world.fake_pipeline(host, work, name="timing-fake", camera="render_s: 0.008",
                                             controller="type: proportional, gain: 0.5",
                                             tolerance_px=1e-9, max_steps=steps)
    return run_pipeline(pipeline).summary


def run_timing(work: Path, steps: int) -> list[dict]:
    rows = [timing_row("no SAPIEN: kinematic world, GIL-free 8 ms render", fake_world_summary(work, steps))]
    print(f"  kinematic world: done (load {load()})", flush=True)
    for index, (name, overrides) in enumerate(TIMING_CASES):
        summary = uvs_run(overrides + FAST_PROBES + [f"task.max_steps={steps}"], work / f"timing{index}")
        rows.append(timing_row(name, summary))
        print(f"  {name}: done ({summary['end_reason']}; load {load()})", flush=True)
    return rows


# ----- repeated convergence --------------------------------------------------------------------------
def run_repeats(work: Path, repeats: int) -> list[dict]:
    """The paper scenario in realtime, `repeats` times: realtime runs differ from run to run."""
    rows = []
    for index in range(repeats):
        summary = uvs_run([], work / f"repeat{index}")
        final, true = summary["final_error_px"], summary["final_true_error_px"]
        controller = summary["schedule_timing"]["threads"]["controller"]
        rows.append({
            "run": index + 1,
            "converged": "yes" if summary["converged"] else "no",
            "steps": summary["steps"],
            "final error px": "-" if final is None else f"{final:.3f}",
            "true error px": "-" if true is None else f"{true:.3f}",
            "ctrl jitter p99 ms": f"{controller['jitter_p99_ms']:.2f}",
            "wall s": f"{summary['wall_time_s']:.0f}",
            "end": summary["end_reason"][:60],
        })
        print(f"  run {index + 1}: {summary['end_reason'][:80]} (load {load()})", flush=True)
    return rows


# ----- latency sweep ----------------------------------------------------------------------------------
def latency_row(latency: float, compensated: bool, summary: dict) -> dict:
    timing = summary.get("schedule_timing") or {}
    use = (timing.get("feature_latency_ms") or {}).get("p50")
    final, true = summary["final_error_px"], summary["final_true_error_px"]
    return {
        "camera latency s": f"{latency:.3f}",
        "latency compensation": "on" if compensated else "off (paper)",
        "converged": "yes" if summary["converged"] else "no",
        "steps": summary["steps"],
        "final error px": "-" if final is None else f"{final:.3f}",
        "true error px": "-" if true is None else f"{true:.3f}",
        "feature age p50 ms": "-" if use is None else f"{use:.0f}",
        "end": summary["end_reason"][:60],
    }


def run_latency(work: Path, latencies: list[float]) -> list[dict]:
    rows = []
    for compensated in (True, False):
        for latency in latencies:
            overrides = [f"camera.latency_s={latency}", f"schedule.max_feature_age_s={latency + 0.25}",
                         f"schedule.latency_compensation={str(compensated).lower()}"]
            name = f"latency{latency:.3f}_{'on' if compensated else 'off'}".replace(".", "_")
            summary = uvs_run(overrides, work / name)
            rows.append(latency_row(latency, compensated, summary))
            print(f"  latency {latency:.3f} s, compensation {'on' if compensated else 'off'}: "
                  f"{rows[-1]['converged']} after {summary['steps']} steps (load {load()})", flush=True)
            if rows[-1]["converged"] == "no":
                break
    return rows


# ----- output -------------------------------------------------------------------------------------------
def table(rows: list[dict]) -> str:
    if not rows:
        return "(none)"
    keys = list(rows[0])
    widths = {k: max(len(k), *(len(str(r[k])) for r in rows)) for k in keys}
    lines = ["  ".join(k.ljust(widths[k]) for k in keys)]
    lines += ["  ".join(str(r[k]).ljust(widths[k]) for k in keys) for r in rows]
    return "\n".join(lines)


def markdown(rows: list[dict]) -> str:
    if not rows:
        return "(none)"
    keys = list(rows[0])
    lines = ["| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
    lines += ["| " + " | ".join(str(r[k]) for k in keys) + " |" for r in rows]
    return "\n".join(lines)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--part", choices=["all", "timing", "repeat", "latency"], default="all")
    parser.add_argument("--timing-steps", type=int, default=750, help="control steps per timing run (50 Hz)")
    parser.add_argument("--repeats", type=int, default=5, help="realtime runs of the paper scenario")
    parser.add_argument("--latencies", default="0,0.05,0.1,0.2,0.3,0.5",
                        help="camera latency_s values, s, tried in order until one fails")
    parser.add_argument("--rate-factor", type=float, default=1.0,
                        help="schedule.rate_factor (sim s per wall s) for the SAPIEN runs")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY.PATH=VALUE",
                        help="extra override for every SAPIEN run, e.g. --set camera.supersample=1 (repeatable)")
    parser.add_argument("--keep", type=Path, help="keep the run directories here")
    args = parser.parse_args()
    BASE.extend([f"schedule.rate_factor={args.rate_factor}"] + args.overrides)
    work = args.keep or Path(tempfile.mkdtemp(prefix="uvs-realtime-bench-"))
    work.mkdir(parents=True, exist_ok=True)
    print(f"load average at start: {load()}  ({os.cpu_count()} CPUs); overrides {BASE}", flush=True)
    sections = []
    if args.part in ("all", "timing"):
        sections.append(("Estimator + controller compute per step, isolated (one thread)", isolated_compute()))
        print("controller at 50 Hz while rendering:", flush=True)
        sections.append(("Controller at 50 Hz while the camera renders (realtime, paper scenario)",
                         run_timing(work, args.timing_steps)))
    if args.part in ("all", "repeat"):
        print("repeated runs:", flush=True)
        sections.append((f"Paper scenario in realtime, {args.repeats} runs", run_repeats(work, args.repeats)))
    if args.part in ("all", "latency"):
        print("latency sweep:", flush=True)
        latencies = [float(v) for v in args.latencies.split(",")]
        sections.append(("Camera latency sweep (realtime, paper scenario, the example's 0.1 px criterion)",
                         run_latency(work, latencies)))
    print(f"\nload average at end: {load()}\n")
    for title, rows in sections:
        print(f"{title}\n{table(rows)}\n")
    print("## Markdown\n")
    for title, rows in sections:
        print(f"### {title}\n\n{markdown(rows)}\n")
    print(f"run directories: {work}")
    write_results(f"realtime_{args.part}", {title: rows for title, rows in sections})
    return 0


if __name__ == "__main__":
    sys.exit(main())
