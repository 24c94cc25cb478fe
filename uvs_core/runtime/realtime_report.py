"""The realtime schedule's timing report: what each thread achieved against its period, and how
old the data were when used. Goes into summary.json ("schedule_timing") and the terminal summary."""

from __future__ import annotations

from array import array

from .periodic import percentiles

THREAD_ORDER = ("controller", "estimator", "features", "arm")


class LatencyLog:
    """Latencies in seconds, each list appended to by one thread only.

    feature_use : controller tick - capture time of the features it used (data clock)
    publish : features published - capture time (data clock): render, delivery, extraction
    command : command published by the controller -> accepted by the driver (wall clock)
    """

    def __init__(self):
        self.feature_use = array("d")
        self.publish = array("d")
        self.command = array("d")


def _ms(values) -> dict:
    return percentiles([1000.0 * v for v in values])


def timing_report(run, switch_interval_s: float) -> dict:
    """`run` is a realtime.RealtimeRun whose threads have been joined."""
    return {
        "schedule": "realtime",
        "rate_factor": run.clock.rate_factor,
        "gil_switch_interval_s": switch_interval_s,
        "threads": {name: run.stats[name].summary() for name in THREAD_ORDER},
        "feature_latency_ms": _ms(run.latency.feature_use),
        "feature_pipeline_ms": _ms(run.latency.publish),
        "command_latency_ms": _ms(run.latency.command),
        "joint_pairing": dict(run.pairing),
        "watchdog_stops": run.watchdog_stops,
        "commands_superseded": run.commands_superseded,  # replaced by a newer one before the arm thread sent it
        "commands_dropped_after_halt": run.port.dropped_after_halt,
        "commands_clamped_by_driver": run.port.driver_clamped,
        "steps_after_stop_decision": run.steps_after_finish,
        "failed_thread": run.failure[0] if run.failure else None,
        "threads_not_joined": list(run.not_joined),
        "halt_failures": list(run.port.halt_failures),
    }


def _f(value, digits: int = 2) -> str:
    return "-" if value is None else f"{value:.{digits}f}"


def format_timing(report: dict | None) -> list[str]:
    """Terminal lines for a timing report (empty for a schedule that has none)."""
    if not report:
        return []
    lines = ["  realtime threads, ms (achieved period p50/p99/max, jitter p99 |period - T|, compute p50/p99/max):"]
    for name, s in report["threads"].items():
        period, compute = s["achieved_period_ms"], s["compute_ms"]
        lines.append(f"    {name:<10} T {s['period_ms']:6.2f}  period {_f(period['p50'])}/{_f(period['p99'])}/"
                     f"{_f(period['max'])}  jitter {_f(s['jitter_p99_ms'])}  misses {s['deadline_misses']}/{s['ticks']}"
                     f"  compute {_f(compute['p50'], 3)}/{_f(compute['p99'], 3)}/{_f(compute['max'], 3)}"
                     + ("  [SCHED_FIFO]" if s.get("os_priority", "").startswith("SCHED_FIFO") else ""))
    use, pipeline, command = report["feature_latency_ms"], report["feature_pipeline_ms"], report["command_latency_ms"]
    lines.append(f"    feature latency capture -> controller p50/p99/max {_f(use['p50'], 1)}/{_f(use['p99'], 1)}/"
                 f"{_f(use['max'], 1)} ms (capture -> published {_f(pipeline['p50'], 1)}/{_f(pipeline['p99'], 1)}/"
                 f"{_f(pipeline['max'], 1)}); command -> driver {_f(command['p50'])}/{_f(command['p99'])} ms")
    if report.get("threads_not_joined"):
        lines.append(f"  WARNING: threads still running at exit: {', '.join(report['threads_not_joined'])}")
    return lines
