"""The one-screen summary printed at the end of `uvs run`."""

from __future__ import annotations

import sys

from .realtime.metrics import format_timing
from .runner import RunResult


def _px(value) -> str:
    return "-" if value is None else f"{value:.4f} px"


def print_summary(result: RunResult, stream=None) -> None:
    stream = stream or sys.stdout
    s = result.summary
    status = "CONVERGED" if s["converged"] else "NOT CONVERGED"
    lines = [
        f"{status}: {s['end_reason']}",
        f"  steps {s['steps']}   simulated {s['sim_time_s'] or 0:.2f} s   wall {s['wall_time_s']:.1f} s",
        *([f"  time to converge {s['time_to_converge_s']:.2f} s (from the first exploratory move at the start)"
           + (f"; goal Jacobian probed in {s['goal_probe_time_s']:.2f} s" if s.get("goal_probe_time_s") else "")]
          if s.get("time_to_converge_s") is not None else []),
        f"  final error {_px(s['final_error_px'])} measured, {_px(s['final_true_error_px'])} true",
    ]
    if s.get("final_translation_error_mm") is not None:
        lines.append(f"  camera pose error {s['final_translation_error_mm']:.2f} mm, "
                     f"{s['final_rotation_error_deg']:.3f} deg")
    lines.append(f"  peak joint velocity {s['peak_joint_velocity_rad_s']:.3f} rad/s")
    per_step = s.get("wall_ms_per_control_step") or {}
    if per_step:
        lines.append("  wall ms per control step: " + "  ".join(f"{k} {v:.2f}" for k, v in per_step.items()))
    reprobes = s.get("reprobes") or []
    if reprobes:
        lines.append(f"  re-probes {len(reprobes)}: " + ", ".join(
            f"step {r['step']} at {r['error_px']:.3f} px" + (" (skipped)" if r.get("skipped") else "")
            for r in reprobes))
    lines.extend(format_timing(s.get("schedule_timing")))
    for failure in s.get("stop_failures", []):
        lines.append(f"  WARNING: stop command failed: {failure}")
    lines.append(f"  run directory: {result.run_dir}")
    print("\n".join(lines), file=stream)
