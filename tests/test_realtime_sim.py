"""The realtime schedule on the real pipeline: SAPIEN arm and camera (physics in its own thread
on the wall clock, renders on the CPU), white-blob features, the paper's Kalman filter and
proportional law."""

import json
import signal
import time
from pathlib import Path

import numpy as np
import pytest
import realtime_fakes
from cli import start_uvs

from uvs_core.config import load_pipeline
from uvs_core.runtime.recorder import read_steps
from uvs_core.runtime.runner import run_pipeline

pytestmark = [pytest.mark.sim, pytest.mark.slow]

PAPER = Path(__file__).resolve().parent.parent / "examples" / "four_dots.yaml"
REALTIME = ["schedule.mode=realtime", "record.progress=false", "record.plots=false"]
# The tests that stop a run early check the way out, not the servoing: shorter exploratory moves
# (0.2 s instead of 0.5 s each, the same size) and a low gain that keeps the dots in view.
GENTLE = ["schedule.probe_duration_s=0.2", "controller.gain=0.2", "schedule.reprobe_on_stall=false"]
# The run stops on the measured error (< 0.1 px for hold_steps); the true error differs from it
# by the render's centroid noise (~0.02 px per coordinate, ~0.05 px over the 8).
TRUE_ERROR_MARGIN_PX = 0.05


def test_paper_scenario_converges_in_realtime(uvs_host, tmp_path):
    """The example as it is, with only the schedule switched: renders in a child process, the
    controller and arm threads at real-time priority (as root), latency compensation on."""
    pipeline = load_pipeline(PAPER, uvs_host, REALTIME + [f"record.dir={tmp_path}", "record.name=paper"])
    result = run_pipeline(pipeline)
    summary = result.summary
    assert result.exit_code == 0, summary["end_reason"]
    tolerance = pipeline.config.task.tolerance_px
    assert summary["converged"] and summary["final_error_px"] < tolerance
    assert summary["final_true_error_px"] < tolerance + TRUE_ERROR_MARGIN_PX
    assert summary["peak_joint_velocity_rad_s"] <= 3.15 + 1e-9
    timing = summary["schedule_timing"]
    assert timing["threads"]["controller"]["ticks"] >= summary["steps"]
    assert timing["failed_thread"] is None and timing["threads_not_joined"] == []


def test_a_stage_that_raises_mid_run_stops_the_sim_arm_and_keeps_the_record(fake_host, tmp_path, monkeypatch):
    from uvs_plugins.sapien_sim.arm import SapienArm

    commands = []
    original = SapienArm.send_velocity

    def send_velocity(self, u):
        sent = original(self, u)
        commands.append((time.monotonic(), self.sim_time, np.array(sent)))
        return sent

    monkeypatch.setattr(SapienArm, "send_velocity", send_velocity)
    realtime_fakes.FAILURE_TIMES.clear()
    pipeline = load_pipeline(PAPER, fake_host, REALTIME + GENTLE + [
        f"record.dir={tmp_path}", "record.name=raise", "controller.type=failing_proportional",
        "controller.fail_at_step=25"])
    result = run_pipeline(pipeline)
    assert result.exit_code == 4
    assert "controller thread failed: RuntimeError: injected failure at step 25" in result.summary["end_reason"]
    rows = read_steps(result.run_dir)
    assert [row["step"] for row in rows] == list(range(1, len(rows) + 1))
    assert len((result.run_dir / "steps.jsonl").read_text().splitlines()) == len(rows)
    # the controller is asked only when features are fresh: its 25th call came after 24 such steps
    assert sum(row["zero_reason"] is None for row in rows) == 24
    failed_at = realtime_fakes.FAILURE_TIMES[-1]
    before = [(sim, u) for wall, sim, u in commands if wall < failed_at]
    after = [(sim, u) for wall, sim, u in commands if wall >= failed_at]
    assert not np.all(before[-1][1] == 0)  # it was moving until then
    first_zero = next(i for i, (_, u) in enumerate(after) if np.all(u == 0))
    # at most the command already on its way (the arm thread may be waiting for a render to
    # release the world) goes out after the failure, then zero, and zero it stays
    assert first_zero <= 1 and all(np.all(u == 0) for _, u in after[first_zero:])
    # within one control period of sim time after the failing tick's joint state (a render
    # stalls physics and the stop alike; the joint state is at most one sample, 5 ms, old)
    assert after[first_zero][0] - realtime_fakes.FAILURE_JOINT_TIMES[-1] <= 0.02 + 0.005 + 1e-9


def test_sigint_during_uvs_run_stops_the_arm_and_exits_130(tmp_path):
    process = start_uvs("run", str(PAPER), "--set", f"record.dir={tmp_path}", "--set", "record.name=sigint",
                        *[arg for o in REALTIME + GENTLE for arg in ("--set", o)])
    run_dir = tmp_path / "sigint"
    deadline = time.monotonic() + 120  # teach + 6 probes take ~5 s alone, much longer on a loaded machine
    while not ((run_dir / "steps.jsonl").exists() and len(read_steps(run_dir)) >= 20):
        assert process.poll() is None, process.communicate()
        assert time.monotonic() < deadline, "no 20 servo steps within 120 s"
        time.sleep(0.1)
    process.send_signal(signal.SIGINT)
    out, err = process.communicate(timeout=30)
    assert process.returncode == 130, (out, err)
    assert "stopped by SIGINT" in out
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["exit_code"] == 130 and summary["end_reason"] == "stopped by SIGINT"
    assert summary["stop_failures"] == [] and summary["schedule_timing"]["halt_failures"] == []
    assert summary["schedule_timing"]["threads_not_joined"] == []
    rows = read_steps(run_dir)
    assert len(rows) == len((run_dir / "steps.jsonl").read_text().splitlines()) == summary["steps"] >= 20
