"""What the realtime threads measure, and the timing report made of it: what each thread achieved
against its period, how old the data were when used, what became of the commands. The report goes
into summary.json ("schedule_timing") and the terminal summary."""

from __future__ import annotations

from array import array

from ..commands import ArmCommands
from .periodic import ThreadStats, percentiles

THREAD_ORDER = ("controller", "estimator", "features", "arm")


class RealtimeMetrics:
    """Every field is written by one thread only, and read once the threads have been joined.

    threads : ThreadStats of each thread
    feature_use : controller tick - capture time of the features it used, s (data clock)
    feature_pipeline : features published - capture time, s (data clock): render, delivery, extraction
    command_latency : command published by the controller -> accepted by the driver, s (wall clock)
    joint_pairing : how many frames were paired with joints each way (see JointHistory.at)
    watchdog_stops : the controller was silent for COMMAND_HOLD_PERIODS: the arm thread stopped the arm
    commands_superseded : replaced by a newer one before the arm thread sent it
    steps_after_stop_decision : computed before the stop decision reached the controller (not recorded)
    """

    def __init__(self, periods_s: dict[str, float], rate_factor: float, gil_switch_interval_s: float):
        self.rate_factor, self.gil_switch_interval_s = rate_factor, gil_switch_interval_s
        self.threads = {name: ThreadStats(name, periods_s[name]) for name in THREAD_ORDER}
        self.feature_use = array("d")
        self.feature_pipeline = array("d")
        self.command_latency = array("d")
        self.joint_pairing: dict[str, int] = {}
        self.watchdog_stops = 0
        self.commands_superseded = 0
        self.steps_after_stop_decision = 0

    def pause(self) -> None:
        """The threads stop for a while (a re-probe): the gap is no period."""
        for stats in self.threads.values():
            stats.pause()

    def report(self, commands: ArmCommands, failed_thread: str | None, not_joined: list[str]) -> dict:
        return {
            "schedule": "realtime",
            "rate_factor": self.rate_factor,
            "gil_switch_interval_s": self.gil_switch_interval_s,
            "threads": {name: stats.summary() for name, stats in self.threads.items()},
            "feature_latency_ms": _ms(self.feature_use),
            "feature_pipeline_ms": _ms(self.feature_pipeline),
            "command_latency_ms": _ms(self.command_latency),
            "joint_pairing": dict(self.joint_pairing),
            "watchdog_stops": self.watchdog_stops,
            "commands_superseded": self.commands_superseded,
            "commands_dropped_after_halt": commands.counts.dropped_after_halt,
            "commands_clamped_by_driver": commands.counts.driver_clamped,
            "steps_after_stop_decision": self.steps_after_stop_decision,
            "failed_thread": failed_thread,
            "threads_not_joined": list(not_joined),
            "halt_failures": list(commands.halt_failures),
        }


def _ms(values) -> dict:
    return percentiles([1000.0 * v for v in values])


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
