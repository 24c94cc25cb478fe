"""What a run counted, gathered once from its parts when it ends: summary.json is made from it."""

from __future__ import annotations

from dataclasses import dataclass, field

from ..errors import UvsError


@dataclass(frozen=True)
class RunStats:
    """Every number of the summary that a run's parts counted (the defaults: a run that never
    started servoing)."""

    converged: bool = False
    end_reason: str = ""
    steps: int = 0
    last_row: dict = field(default_factory=dict)
    start_time_s: float | None = None
    goal_probe_time_s: float | None = None
    faults_injected: int = 0
    frames_repeated: int = 0
    samples_unchanged: int = 0
    camera_faults_injected: dict = field(default_factory=dict)
    outliers_gated: int = 0
    peak_joint_velocity_rad_s: float = 0.0
    commands_limited: dict = field(default_factory=dict)
    command_path: dict = field(default_factory=dict)
    safety_limits: dict | None = None
    reprobes: list = field(default_factory=list)
    blocked_by_limit: list = field(default_factory=list)  # each block by a joint at its limit and what was done
    timing: dict = field(default_factory=dict)
    schedule_timing: dict | None = None
    stop_failures: list = field(default_factory=list)
    tracking: dict | None = None  # a tracking task's score (tracking_score.py)


def build_summary(stats: RunStats, error: BaseException | None, exit_code: int, wall_s: float) -> dict:
    """summary.json (docs/record-format.md): the run's counts, how it ended and what it cost."""
    row = stats.last_row
    truth = row.get("truth") or {}
    converged = stats.converged and error is None
    reason = (f"{type(error).__name__}: {error}" if error is not None and not isinstance(error, UvsError)
              else str(error) if error is not None else stats.end_reason)
    return {
        "converged": converged,
        "end_reason": reason,
        "exit_code": exit_code,
        "steps": stats.steps,
        "sim_time_s": row.get("t"),
        "start_time_s": stats.start_time_s,
        "time_to_converge_s": row["t"] - stats.start_time_s if converged and stats.start_time_s is not None else None,
        "goal_probe_time_s": stats.goal_probe_time_s,
        "faults_injected": stats.faults_injected,
        "frames_repeated": stats.frames_repeated,
        "samples_unchanged": stats.samples_unchanged,
        "camera_faults_injected": stats.camera_faults_injected,
        "outliers_gated": stats.outliers_gated,
        "final_error_px": row.get("error_px"),
        "final_true_error_px": truth.get("error_px"),
        "final_translation_error_mm": truth.get("translation_error_mm"),
        "final_rotation_error_deg": truth.get("rotation_error_deg"),
        "peak_joint_velocity_rad_s": stats.peak_joint_velocity_rad_s,
        "commands_limited": stats.commands_limited,
        "command_path": stats.command_path,
        "safety_limits": stats.safety_limits,
        "wall_time_s": wall_s,
        "wall_ms_per_control_step": {name: t["total_s"] * 1000.0 / max(stats.steps, 1)
                                     for name, t in stats.timing.items()},
        "reprobes": stats.reprobes,
        "blocked_by_limit": stats.blocked_by_limit,
        "timing": stats.timing,
        "schedule_timing": stats.schedule_timing,
        "stop_failures": stats.stop_failures,
        **({"tracking": stats.tracking} if stats.tracking is not None else {}),
    }
