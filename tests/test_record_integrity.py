"""The record survives what ends a run: kill -9 leaves every complete line of steps.jsonl
readable, SIGTERM writes the summary (lockstep schedule; the realtime one is in
test_realtime_signals.py), and a run directory that cannot be written, or a disk without room,
is a config error (exit 2) before any device is touched."""

import json
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from uvs_core.errors import ExitCode
from uvs_core.runtime import recorder as record_module
from uvs_core.runtime.recorder import read_steps
from uvs_core.runtime.runner import run_pipeline
from uvs_core.testing import kinematic_world

SCRIPT = textwrap.dedent("""
    import json, sys
    from uvs_core.runtime.runner import run_pipeline
    from uvs_core.testing import builtin_host, kinematic_world

    host = builtin_host(kinematic_world)
    pipeline = kinematic_world.fake_pipeline(host, {record_dir!r}, name="run", tolerance_px=1.0e-9,
                                             max_steps=100000, mode="lockstep")
    result = run_pipeline(pipeline)
    world = kinematic_world.WORLDS[-1]
    print(json.dumps({{"exit_code": result.exit_code, "last_command": world.commands[-1][2].tolist()}}))
    sys.exit(result.exit_code)
""")


def _start(tmp_path):
    script = tmp_path / "run.py"
    script.write_text(SCRIPT.format(record_dir=str(tmp_path / "runs")))
    return subprocess.Popen([sys.executable, str(script)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _wait_for_lines(path: Path, count: int, process, timeout_s: float = 60.0) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        assert process.poll() is None, process.communicate()
        if path.exists() and path.read_bytes().count(b"\n") >= count:
            return
        time.sleep(0.02)
    process.kill()
    raise AssertionError(f"no {count} recorded steps within {timeout_s} s")


def test_kill_9_mid_run_leaves_every_complete_line_readable(tmp_path):
    process = _start(tmp_path)
    steps = tmp_path / "runs" / "run" / "steps.jsonl"
    _wait_for_lines(steps, 200, process)
    process.send_signal(signal.SIGKILL)
    process.communicate(timeout=30)
    data = steps.read_bytes()
    complete = data[:data.rfind(b"\n") + 1].decode().splitlines()
    assert len(complete) >= 200
    assert [json.loads(line)["step"] for line in complete] == list(range(1, len(complete) + 1))
    assert len(read_steps(steps.parent)) == len(complete)  # a line cut short by the kill is skipped


def test_sigterm_in_lockstep_stops_the_arm_and_writes_the_summary(tmp_path):
    process = _start(tmp_path)
    run_dir = tmp_path / "runs" / "run"
    _wait_for_lines(run_dir / "steps.jsonl", 50, process)
    process.send_signal(signal.SIGTERM)
    out, err = process.communicate(timeout=60)
    assert process.returncode == ExitCode.TERMINATED, err
    assert json.loads(out.strip().splitlines()[-1])["last_command"] == [0.0] * 6  # what the arm received last
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["end_reason"] == "stopped by SIGTERM" and summary["exit_code"] == 143
    assert summary["steps"] == len(read_steps(run_dir))


def test_a_run_directory_that_cannot_be_created_is_a_config_error_before_any_device(tmp_path, fake_host):
    blocker = tmp_path / "a_file"
    blocker.write_text("not a folder")
    worlds = len(kinematic_world.WORLDS)
    with pytest.raises(Exception) as caught:
        run_pipeline(kinematic_world.fake_pipeline(fake_host, str(blocker / "runs"), mode="lockstep"))
    assert getattr(caught.value, "exit_code", None) == ExitCode.CONFIG
    assert str(caught.value).startswith("record.dir at fake.yaml:")
    assert "cannot create the run directory" in str(caught.value)
    assert len(kinematic_world.WORLDS) == worlds  # no arm was connected


def test_a_disk_without_room_for_the_run_is_a_config_error_before_any_device(tmp_path, fake_host, monkeypatch):
    monkeypatch.setattr(record_module.shutil, "disk_usage", lambda path: type("Usage", (), {"free": 5_000_000})())
    worlds = len(kinematic_world.WORLDS)
    with pytest.raises(Exception) as caught:
        run_pipeline(kinematic_world.fake_pipeline(fake_host, str(tmp_path / "runs"), name="full",
                                                   mode="lockstep"))
    assert getattr(caught.value, "exit_code", None) == ExitCode.CONFIG and "5 MB free" in str(caught.value)
    assert not (tmp_path / "runs" / "full").exists() and len(kinematic_world.WORLDS) == worlds


def test_a_disk_filling_up_mid_run_stops_the_arm_and_keeps_the_steps_before(tmp_path, fake_host, monkeypatch):
    original = record_module.RunRecorder.step

    def step(self, row):
        if self.rows == 30:
            self._steps.write = lambda text: (_ for _ in ()).throw(OSError(28, "No space left on device"))
        original(self, row)

    monkeypatch.setattr(record_module.RunRecorder, "step", step)
    result = run_pipeline(kinematic_world.fake_pipeline(fake_host, str(tmp_path / "runs"), name="full",
                                                        mode="lockstep", tolerance_px=1e-9))
    assert result.exit_code == ExitCode.STAGE_FAILED
    assert "recording step 31 failed (the disk is full)" in result.summary["end_reason"]
    assert len(read_steps(result.run_dir)) == 30
    assert kinematic_world.WORLDS[-1].commands[-1][2].tolist() == [0.0] * 6


def test_a_write_error_names_the_step_the_error_and_where_the_steps_before_are(tmp_path):
    recorder = record_module.RunRecorder(tmp_path)
    recorder.step({"k": 1})
    recorder._steps.write = lambda text: (_ for _ in ()).throw(OSError(5, "Input/output error"))
    with pytest.raises(record_module.RunAborted) as caught:
        recorder.step({"k": 2})
    assert str(caught.value) == (f"recording step 2 failed: Input/output error; the 1 steps before it are in "
                                 f"{tmp_path / 'steps.jsonl'}")  # not "the disk is full": it is not
    recorder.close()


def test_reading_the_steps_skips_a_last_line_cut_short_and_keeps_the_rest(tmp_path):
    (tmp_path / "steps.jsonl").write_text('{"k": 1}\n{"k": 2}\n{"k": 3, "f": [1.0, 2')
    assert read_steps(tmp_path) == [{"k": 1}, {"k": 2}]
