"""`uvs export` of a run recorded on the projection backend (no SAPIEN) with a camera.avi of made-up
frames beside it: both containers read back with other code than wrote them, every row and frame
there, in time order; the default output paths; the note about frames without a capture time."""

from __future__ import annotations

import json
from collections import Counter
from pathlib import Path

import numpy as np
import pytest

from uvs_core.bench.suite import PROJECTED_WORLD
from uvs_core.cli import main
from uvs_core.errors import ExitCode
from uvs_core.runtime.recorder import read_steps
from uvs_core.runtime.video import TIMES_FILE, FrameVideo

pytest.importorskip("rosbags", reason="the `export` extra (rosbags, mcap) is not installed")
pytest.importorskip("mcap", reason="the `export` extra (rosbags, mcap) is not installed")

from checkout import ROOT  # noqa: E402
from test_export import read_mcap, read_rosbag2  # noqa: E402

STEPS, FRAMES = 12, 4


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory) -> Path:
    tmp_path = tmp_path_factory.mktemp("export_projected")
    assert main(["run", str(ROOT / "examples" / "four_dots_fast.yaml"), "--set", f"task.max_steps={STEPS}",
                 "--set", "record.plots=false", "--set", "record.progress=false", "--set", f"record.dir={tmp_path}",
                 "--set", "record.name=run", *(arg for o in PROJECTED_WORLD for arg in ("--set", o))]) in (0, 1)
    run = tmp_path / "run"
    rows = read_steps(run)
    video = FrameVideo(run / "camera.avi", fps=50)
    for k in range(FRAMES):  # frames between the steps: 32, 64, 96, 128 grey
        video.write(np.full((24, 32), 32 * (k + 1), dtype=np.uint8), (rows[k]["t"] + rows[k + 1]["t"]) / 2)
    video.close()
    return run


@pytest.mark.parametrize("fmt, reader", [("mcap", read_mcap), ("rosbag2", read_rosbag2)])
def test_every_row_and_frame_reads_back_in_time_order(run_dir, tmp_path, fmt, reader, capsys):
    out = tmp_path / f"bag-{fmt}"
    assert main(["export", str(run_dir), "--format", fmt, "-o", str(out)]) == ExitCode.OK
    rows = read_steps(run_dir)
    assert capsys.readouterr().out.strip() == f"{out}: {7 * len(rows) + 1 + FRAMES} messages " \
                                              f"({len(rows)} steps, {FRAMES} images)"
    messages = reader(out)
    assert Counter({topic: len(entries) for topic, entries in messages.items()}) == {
        "/uvs/joint_states": len(rows), "/uvs/joint_velocity_command": len(rows), "/uvs/features": len(rows),
        "/uvs/features_goal": 1, "/uvs/error_px": len(rows), "/uvs/cond_j_hat": len(rows),
        "/uvs/truth/error_px": len(rows), "/uvs/truth/camera_pose": len(rows), "/uvs/camera/image_raw": FRAMES}
    for (time, joints), row in zip(messages["/uvs/joint_states"], rows, strict=True):
        assert time == round(row["t"] * 1e9) and list(joints.position) == row["q"]
    for (_, error), (_, cond), row in zip(messages["/uvs/truth/error_px"], messages["/uvs/cond_j_hat"], rows,
                                          strict=True):
        assert error.data == row["truth"]["error_px"] and cond.data == row["cond_J_hat"]
    times = [json.loads(line)["t"] for line in (run_dir / TIMES_FILE).read_text().splitlines()]
    for k, (time, image) in enumerate(messages["/uvs/camera/image_raw"]):
        assert time == round(times[k] * 1e9) and (image.height, image.width, image.encoding) == (24, 32, "bgr8")
        pixels = np.frombuffer(bytes(image.data), np.uint8)
        assert abs(int(np.median(pixels)) - 32 * (k + 1)) <= 2  # MJPG is lossy


def test_the_default_outputs_are_in_the_run_directory(run_dir, tmp_path, capsys):
    import shutil
    copy = tmp_path / "copied_run"
    shutil.copytree(run_dir, copy)
    assert main(["export", str(copy), "--format", "mcap"]) == ExitCode.OK
    assert (copy / "copied_run.mcap").stat().st_size > 0
    assert main(["export", str(copy), "--format", "rosbag2"]) == ExitCode.OK
    assert (copy / "rosbag2" / "metadata.yaml").exists()
    out = capsys.readouterr().out
    assert f"{copy / 'copied_run.mcap'}: " in out and f"{copy / 'rosbag2'}: " in out and "no capture time" not in out


def test_frames_without_a_capture_time_are_left_out_and_said(run_dir, tmp_path, capsys):
    import shutil
    copy = tmp_path / "run"
    shutil.copytree(run_dir, copy)
    lines = (copy / TIMES_FILE).read_text().splitlines()
    (copy / TIMES_FILE).write_text("\n".join(lines[:1]) + "\n")
    assert main(["export", str(copy), "--format", "rosbag2", "-o", str(tmp_path / "bag")]) == ExitCode.OK
    out = capsys.readouterr().out
    assert f" 1 images); {FRAMES - 1} frames of camera.avi have no capture time (no camera.jsonl) and were " \
           "left out" in out
    assert len(read_rosbag2(tmp_path / "bag")["/uvs/camera/image_raw"]) == 1
