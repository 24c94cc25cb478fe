"""SIGINT and SIGTERM during a realtime run (in a subprocess, on the kinematic test world): the
arm is commanded to zero within one control period, every thread is joined, the record is
intact, and the process exits 130 / 143 saying why."""

import json
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from uvs_core.runtime.recorder import read_steps

CONTROL_PERIOD_S = 0.02

SCRIPT = textwrap.dedent("""
    import json, sys, time
    import numpy as np
    from uvs_core.runtime.runner import run_pipeline
    from uvs_core.runtime.session import TerminationSignals
    from uvs_core.testing import builtin_host, kinematic_world

    handled = []
    original_handle = TerminationSignals._handle

    def handle(self, signum, frame):  # note when the process reacts to the signal
        handled.append(time.monotonic())
        original_handle(self, signum, frame)

    TerminationSignals._handle = handle

    host = builtin_host(kinematic_world)
    # a tolerance it cannot reach, so the run is still going when the signal comes
    result = run_pipeline(kinematic_world.fake_pipeline(host, {record_dir!r}, name="sig", tolerance_px=1.0e-9))
    world = kinematic_world.WORLDS[-1]
    print(json.dumps({{"exit_code": result.exit_code, "end_reason": result.summary["end_reason"],
                      "commands": [(t, u.tolist()) for t, _, u in world.commands],
                      "timing": result.summary["schedule_timing"], "handled": handled}}))
    sys.exit(result.exit_code)
""")


def _wait_for_steps(run_dir: Path, count: int, process, timeout_s: float = 30.0) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        assert process.poll() is None, process.communicate()
        steps = run_dir / "steps.jsonl"
        if steps.exists() and len(read_steps(run_dir)) >= count:
            return
        time.sleep(0.05)
    process.kill()
    raise AssertionError(f"no {count} steps within {timeout_s} s")


@pytest.mark.parametrize("signum, exit_code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_signal_stops_the_arm_within_a_control_period(tmp_path, signum, exit_code):
    script = tmp_path / "run.py"
    script.write_text(SCRIPT.format(record_dir=str(tmp_path / "runs")))
    process = subprocess.Popen([sys.executable, str(script)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    run_dir = tmp_path / "runs" / "sig"
    _wait_for_steps(run_dir, 20, process)
    sent_at = time.monotonic()
    process.send_signal(signum)
    out, err = process.communicate(timeout=30)
    assert process.returncode == exit_code, err
    report = json.loads(out.strip().splitlines()[-1])
    assert report["end_reason"] == f"stopped by {signum.name}"
    commands = report["commands"]
    # From the moment the process handles the signal (getting a CPU at all can take longer than
    # a period on a loaded 2-core machine, and is not this code's doing) to zero velocity:
    handled_at = report["handled"][0]
    assert handled_at >= sent_at
    first_zero = next(t for t, u in commands if t >= handled_at and u == [0.0] * 6)
    assert first_zero - handled_at < CONTROL_PERIOD_S
    assert all(u == [0.0] * 6 for t, u in commands if t >= first_zero)
    assert report["timing"]["threads_not_joined"] == []
    rows = read_steps(run_dir)
    lines = (run_dir / "steps.jsonl").read_text().splitlines()
    assert len(rows) == len(lines) >= 20  # every line complete
    assert [row["step"] for row in rows] == list(range(1, len(rows) + 1))
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["exit_code"] == exit_code and summary["steps"] == len(rows)
