"""Realtime schedule benchmarks: controller timing at 50 Hz while the camera renders, the
estimator's and controller's compute per step, and how much camera latency the loop tolerates.

    .venv/bin/python benchmarks/realtime_bench.py                 # everything (~10-15 min)
    .venv/bin/python benchmarks/realtime_bench.py --part timing   # timing only (~2 min)
    .venv/bin/python benchmarks/realtime_bench.py --part latency --latencies 0,0.05,0.1

Each pipeline run is a `uvs run` subprocess on examples/four_dots.yaml with
schedule.mode=realtime; numbers come from its summary.json. Timing runs stop after
--timing-steps control steps (converged or not). The latency sweep runs to the paper's
0.1 px criterion and stops at the first latency that fails; max_feature_age_s is raised to
latency + 0.25 s so that it measures the loop's tolerance, not the staleness guard.

--rate-factor 0.5 runs the simulation at half the wall clock (every period, latency and age
limit stays in sim seconds): as on a machine twice as fast, so that a loaded machine does not
decide the latency sweep.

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

ROOT = Path(__file__).resolve().parent.parent
PAPER = ROOT / "examples" / "four_dots.yaml"
# gain 0.5: in realtime a frame comes every ~45 ms on 2 cores and white_blobs re-finds a dot only
# within 20 px of its last position, so the example's lockstep gain moves the image too fast.
# No stall re-probes: in realtime an exploratory move lasts longer than its way back (task.py
# counts waits, and each grab in between takes a frame's time), so every re-probe leaves the arm
# off where it was and knocks a nearly converged error back up to several px.
BASE = ["schedule.mode=realtime", "record.plots=false", "record.progress=false", "controller.gain=0.5",
        "schedule.reprobe_on_stall=false"]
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
def isolated_compute(iterations: int = 3000) -> dict:
    """The Kalman update and the proportional command alone, one thread, on paper-sized data
    (m = 8, n = 6): the floor under the in-pipeline compute times."""
    from uvs_core.records import JointState
    from uvs_plugins.kalman import KalmanJacobian
    from uvs_plugins.proportional import Proportional

    rng = np.random.default_rng(0)
    estimator, controller = KalmanJacobian(), Proportional()
    J0 = rng.normal(0, 300, (8, 6))
    estimator.initialize(8, 6, [(0.01 * np.eye(6)[i], J0[:, i] * 0.01) for i in range(6)])
    joints, limits = JointState(np.zeros(6), np.zeros(6), 0.0, 1), np.full(6, 3.15)
    kf, law = [], []
    for k in range(iterations):
        dq = rng.normal(0, 0.01, 6)
        df = J0 @ dq + rng.normal(0, 0.1, 8)
        t = time.perf_counter()
        J = estimator.update(dq, df, float(k)).J
        t1 = time.perf_counter()
        controller.command(rng.normal(300, 50, 8), np.full(8, 300.0), J, joints, limits)
        kf.append(t1 - t)
        law.append(time.perf_counter() - t1)
    kf, law = np.asarray(kf[100:]) * 1000, np.asarray(law[100:]) * 1000
    return {"kalman_update_ms": (np.percentile(kf, 50), np.percentile(kf, 99)),
            "proportional_ms": (np.percentile(law, 50), np.percentile(law, 99)),
            "sum_p50_ms": np.percentile(kf, 50) + np.percentile(law, 50)}


# ----- timing in the pipeline -----------------------------------------------------------------------
TIMING_CASES = [
    ("paper camera (supersample 2)", []),
    ("supersample 1", ["camera.supersample=1"]),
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
        "frame period p50 ms": f"{f['achieved_period_ms']['p50']:.1f}",
        "feature latency p50/p99 ms": f"{timing['feature_latency_ms']['p50']:.0f}/{timing['feature_latency_ms']['p99']:.0f}",
    }


def fake_world_summary(work: Path, steps: int) -> dict:
    """The same threads and stages (Kalman, proportional) on tests/realtime_fakes.py's kinematic
    world, whose 8 ms 'render' sleeps without the GIL: what the schedule itself achieves."""
    sys.path.insert(0, str(ROOT / "tests"))
    import realtime_fakes
    from uvs_core.host import PluginHost
    from uvs_core.runtime.runner import run_pipeline

    host = PluginHost(discover="builtin", disabled=set())
    host.register(realtime_fakes, "realtime_fakes")
    pipeline = realtime_fakes.fake_pipeline(host, work, name="timing-fake", camera="render_s: 0.008",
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


# ----- latency sweep ----------------------------------------------------------------------------------
def latency_row(latency: float, summary: dict) -> dict:
    timing = summary.get("schedule_timing") or {}
    use = (timing.get("feature_latency_ms") or {}).get("p50")
    final, true = summary["final_error_px"], summary["final_true_error_px"]
    return {
        "camera latency s": f"{latency:.3f}",
        "converged": "yes" if summary["converged"] else "no",
        "steps": summary["steps"],
        "final error px": "-" if final is None else f"{final:.3f}",
        "true error px": "-" if true is None else f"{true:.3f}",
        "feature age p50 ms": "-" if use is None else f"{use:.0f}",
        "peak |u| rad/s": f"{summary['peak_joint_velocity_rad_s']:.2f}",
        "end": summary["end_reason"][:70],
    }


def run_latency(work: Path, latencies: list[float]) -> list[dict]:
    rows = []
    for latency in latencies:
        overrides = [f"camera.latency_s={latency}", f"schedule.max_feature_age_s={latency + 0.25}"] + FAST_PROBES
        summary = uvs_run(overrides, work / f"latency{latency:.3f}".replace(".", "_"))
        rows.append(latency_row(latency, summary))
        print(f"  latency {latency:.3f} s: {'converged' if summary['converged'] else 'FAILED'} "
              f"after {summary['steps']} steps (load {load()})", flush=True)
        if not summary["converged"]:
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
    parser.add_argument("--part", choices=["all", "timing", "latency"], default="all")
    parser.add_argument("--timing-steps", type=int, default=750, help="control steps per timing run (50 Hz)")
    parser.add_argument("--latencies", default="0,0.02,0.05,0.1,0.15,0.2,0.3,0.5",
                        help="camera latency_s values, s, tried in order until one fails")
    parser.add_argument("--rate-factor", type=float, default=1.0,
                        help="schedule.rate_factor (sim s per wall s) for the SAPIEN runs: 0.5 is a machine twice "
                             "as fast, for a sweep that measures the loop rather than a loaded machine")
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
        compute = isolated_compute()
        sections.append(("Estimator + controller compute per step, isolated (one thread, no contention)", [{
            "kalman update p50/p99 ms": "%.3f/%.3f" % compute["kalman_update_ms"],
            "proportional p50/p99 ms": "%.3f/%.3f" % compute["proportional_ms"],
            "sum p50 ms": f"{compute['sum_p50_ms']:.3f}"}]))
        print("controller at 50 Hz while rendering:", flush=True)
        sections.append(("Controller at 50 Hz while the camera renders (realtime, paper scenario)",
                         run_timing(work, args.timing_steps)))
    if args.part in ("all", "latency"):
        print("latency sweep:", flush=True)
        latencies = [float(v) for v in args.latencies.split(",")]
        sections.append(("Camera latency sweep (realtime, paper scenario, 0.1 px criterion)",
                         run_latency(work, latencies)))
    print(f"\nload average at end: {load()}\n")
    for title, rows in sections:
        print(f"{title}\n{table(rows)}\n")
    print("## Markdown\n")
    for title, rows in sections:
        print(f"### {title}\n\n{markdown(rows)}\n")
    print(f"run directories: {work}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
