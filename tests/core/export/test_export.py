"""`uvs export`: a recorded run (lockstep, simulation, camera.avi on) written as MCAP and as
rosbag2, read back with other code than wrote it: the MCAP with mcap-ros2-support's decoder
(which parses the embedded message definitions), the rosbag2 with rosbags' reader. Skipped where
the `export` extra is absent."""

from __future__ import annotations

import json
from collections import Counter, defaultdict
from pathlib import Path

import cv2
import numpy as np
import pytest

from uvs_core.cli import main
from uvs_core.errors import ExitCode
from uvs_core.runtime.recorder import read_steps

pytest.importorskip("rosbags", reason="the `export` extra (rosbags, mcap) is not installed")
pytest.importorskip("mcap", reason="the `export` extra (rosbags, mcap) is not installed")

from checkout import ROOT  # noqa: E402

STEPS = 20


@pytest.fixture(scope="module")
def recorded_run(tmp_path_factory) -> Path:
    tmp_path = tmp_path_factory.mktemp("export")
    main(["run", str(ROOT / "examples" / "four_dots_fast.yaml"), "--set", f"task.max_steps={STEPS}",
          "--set", "record.plots=false", "--set", "record.progress=false", "--set", "record.video=true",
          "--set", f"record.dir={tmp_path}", "--set", "record.name=run"])
    if not (tmp_path / "run" / "steps.jsonl").exists():
        pytest.skip("the simulated run could not start here (SAPIEN or its Vulkan device missing)")
    return tmp_path / "run"


def read_mcap(path: Path) -> dict[str, list]:
    """{topic: [(log time ns, decoded message)]} through mcap-ros2-support's own decoder."""
    decoder = pytest.importorskip("mcap_ros2.decoder", reason="mcap-ros2-support (dev extra) is not installed")
    from mcap.reader import make_reader
    messages: dict[str, list] = defaultdict(list)
    with open(path, "rb") as stream:
        reader = make_reader(stream, decoder_factories=[decoder.DecoderFactory()])
        for _, channel, message, decoded in reader.iter_decoded_messages():
            messages[channel.topic].append((message.log_time, decoded))
    return messages


def read_rosbag2(path: Path) -> dict[str, list]:
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore
    typestore = get_typestore(Stores.ROS2_JAZZY)
    messages: dict[str, list] = defaultdict(list)
    with Reader(path) as reader:
        for connection, timestamp, data in reader.messages():
            messages[connection.topic].append((timestamp, typestore.deserialize_cdr(data, connection.msgtype)))
    return messages


def video_frames(run_dir: Path) -> list[np.ndarray]:
    capture, frames = cv2.VideoCapture(str(run_dir / "camera.avi")), []
    while (read := capture.read())[0]:
        frames.append(read[1])
    return frames


@pytest.mark.sim
@pytest.mark.parametrize("fmt, reader", [("mcap", read_mcap), ("rosbag2", read_rosbag2)])
def test_export_reads_back_with_the_recorded_values(recorded_run, tmp_path, fmt, reader, capsys):
    out = tmp_path / f"bag-{fmt}"
    assert main(["export", str(recorded_run), "--format", fmt, "-o", str(out)]) == ExitCode.OK
    rows, frames = read_steps(recorded_run), video_frames(recorded_run)
    times = [json.loads(line)["t"] for line in (recorded_run / "camera.jsonl").read_text().splitlines()]
    assert f"({STEPS} steps, {len(frames)} images)" in capsys.readouterr().out
    messages = reader(out)
    counts = Counter({topic: len(entries) for topic, entries in messages.items()})
    assert counts == {"/uvs/joint_states": STEPS, "/uvs/joint_velocity_command": STEPS, "/uvs/features": STEPS,
                      "/uvs/features_goal": 1, "/uvs/error_px": STEPS, "/uvs/cond_j_hat": STEPS,
                      "/uvs/truth/error_px": STEPS, "/uvs/truth/camera_pose": STEPS,
                      "/uvs/camera/image_raw": len(frames)}

    row = rows[7]
    t_ns = round(row["t"] * 1e9)
    time, joints = messages["/uvs/joint_states"][7]
    assert time == t_ns == joints.header.stamp.sec * 10**9 + joints.header.stamp.nanosec
    assert list(joints.name) == [f"joint_{i}" for i in range(1, 7)]
    assert list(joints.position) == row["q"] and list(joints.velocity) == row["q_dot"]
    time, command = messages["/uvs/joint_velocity_command"][7]
    assert time == t_ns and list(command.data) == row["u"]
    _, features = messages["/uvs/features"][7]
    assert list(features.data) == row["f"]
    assert [(d.label, d.size, d.stride) for d in features.layout.dim] == [("points", 4, 8), ("uv", 2, 2)]
    _, goal = messages["/uvs/features_goal"][0]
    assert list(goal.data) == row["f_star"]
    _, error = messages["/uvs/error_px"][7]
    assert error.data == row["error_px"]
    _, pose = messages["/uvs/truth/camera_pose"][7]
    cam2world = np.asarray(row["truth"]["cam2world"])
    position = pose.pose.position
    np.testing.assert_allclose([position.x, position.y, position.z], cam2world[:3, 3])
    q = pose.pose.orientation
    x, y, z, w = q.x, q.y, q.z, q.w
    rotation = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                         [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                         [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
    np.testing.assert_allclose(rotation, cam2world[:3, :3], atol=1e-9)

    time, image = messages["/uvs/camera/image_raw"][3]
    assert time == round(times[3] * 1e9)
    assert (image.height, image.width, image.encoding, image.step) == (480, 640, "bgr8", 640 * 3)
    np.testing.assert_array_equal(np.frombuffer(bytes(image.data), np.uint8).reshape(480, 640, 3), frames[3])


def test_export_refuses_an_existing_output_and_a_directory_without_steps(tmp_path, capsys):
    (tmp_path / "steps.jsonl").write_text("")
    (tmp_path / "taken").mkdir()
    assert main(["export", str(tmp_path), "--format", "rosbag2", "-o", str(tmp_path / "taken")]) == ExitCode.CONFIG
    assert "taken exists: remove it or give another -o" in capsys.readouterr().err
    assert main(["export", str(tmp_path / "taken"), "--format", "mcap"]) == ExitCode.CONFIG
    assert "not a run directory (no steps.jsonl)" in capsys.readouterr().err


def test_rotation_to_quaternion_round_trips_every_branch():
    from uvs_core.export.messages import quaternion
    rng = np.random.default_rng(0)
    half_turns = [np.array([1.0, 0, 0, 0]), np.array([0, 1.0, 0, 0]), np.array([0, 0, 1.0, 0]),
                  np.array([0.6, -0.8, 0, 1e-9])]  # 180 deg about an axis: w ~ 0, the hard case
    for v in [*half_turns, *rng.normal(size=(200, 4))]:
        x, y, z, w = v / np.linalg.norm(v) * (1.0 if v[3] >= 0 else -1.0)
        rotation = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                             [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                             [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
        np.testing.assert_allclose(quaternion(rotation), (x, y, z, w), atol=1e-9)
