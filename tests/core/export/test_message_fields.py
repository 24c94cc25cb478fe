"""The exported messages' types and layouts as a ROS 2 reader sees them (float64 arrays whatever
the row's numbers were, integer dimension sizes, empty efforts, mono8 for grey frames), values
the record left out (None as NaN), and a run directory's steps and frames merged in time order
with the frames that have no capture time counted, not exported."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

pytest.importorskip("rosbags", reason="the `export` extra is not installed")

from rosbags.typesys import Stores, get_typestore  # noqa: E402

from uvs_core.export.messages import ExportCounts, MessageBuilder, nanoseconds, run_messages  # noqa: E402
from uvs_core.runtime.video import TIMES_FILE, FrameVideo  # noqa: E402

# a row of whole numbers, as JSON gives them back for values that happened to be integral
INTEGRAL_ROW = {
    "t": 2.0, "q": [0, 1, 2], "q_dot": [0, 0, 1], "u": [1, 0, 0], "f": [10, 20, 30, 40, None, None],
    "f_star": [11, 21, 31, 41, 51, 61], "error_px": None, "cond_J_hat": 7,
    "truth": {"error_px": None, "cam2world": [[1, 0, 0, 1], [0, 1, 0, 2], [0, 0, 1, 3], [0, 0, 0, 1]]},
}


@pytest.fixture(scope="module")
def builder():
    return MessageBuilder(get_typestore(Stores.ROS2_JAZZY))


@pytest.fixture  # built in each test, so mutation testing sees every test that reads a message run through row()
def messages(builder):
    return {m.topic: m.message for m in builder.row(INTEGRAL_ROW, first=True)}


def test_arrays_are_float64_whatever_the_rows_numbers(messages):
    joints = messages["/uvs/joint_states"]
    for values in (joints.position, joints.velocity, messages["/uvs/joint_velocity_command"].data,
                   messages["/uvs/features"].data, messages["/uvs/features_goal"].data):
        assert values.dtype == np.float64
    np.testing.assert_array_equal(messages["/uvs/features"].data, [10, 20, 30, 40, math.nan, math.nan])
    assert joints.effort.dtype == np.float64 and joints.effort.size == 0  # no effort is measured
    assert joints.header.frame_id == ""


def test_dimensions_are_whole_numbers_with_their_labels_and_no_offset(messages):
    for topic, points in (("/uvs/features", 3), ("/uvs/features_goal", 3)):
        layout = messages[topic].layout
        assert [(d.label, d.size, d.stride) for d in layout.dim] == [("points", points, 2 * points), ("uv", 2, 2)]
        assert all(type(d.size) is int and type(d.stride) is int for d in layout.dim)
        assert layout.data_offset == 0
    command = messages["/uvs/joint_velocity_command"].layout
    assert [(d.label, d.size, d.stride) for d in command.dim] == [("joints", 3, 3)] and command.data_offset == 0


def test_values_the_record_left_out_are_nan(messages):
    assert math.isnan(messages["/uvs/error_px"].data) and math.isnan(messages["/uvs/truth/error_px"].data)
    assert messages["/uvs/cond_j_hat"].data == 7.0 and type(messages["/uvs/cond_j_hat"].data) is float


def test_the_pose_of_an_integral_matrix_is_in_floats(messages):
    pose = messages["/uvs/truth/camera_pose"].pose
    position = (pose.position.x, pose.position.y, pose.position.z)
    assert position == (1.0, 2.0, 3.0) and all(isinstance(v, float) for v in position)
    o = pose.orientation
    assert (o.x, o.y, o.z, o.w) == (0.0, 0.0, 0.0, 1.0)


def test_a_grey_frame_is_mono8_and_pixels_are_bytes(builder):
    grey = np.arange(12, dtype=np.int64).reshape(3, 4)
    message = builder.image(5, grey)
    m = message.message
    assert message.time_ns == 5 and m.header.frame_id == "camera_optical"
    assert (m.height, m.width, m.encoding, m.step, m.is_bigendian) == (3, 4, "mono8", 4, 0)
    assert m.data.dtype == np.uint8 and m.data.shape == (12,)
    np.testing.assert_array_equal(m.data, np.arange(12))
    colour = builder.image(6, np.zeros((2, 3, 3), dtype=np.uint8)).message
    assert (colour.encoding, colour.step, colour.is_bigendian) == ("bgr8", 9, 0)


def step_row(t: float) -> dict:
    return {"t": t, "q": [0.0], "q_dot": [0.0], "u": [0.0], "f": [1.0, 2.0], "f_star": [3.0, 4.0],
            "error_px": 1.0, "cond_J_hat": 1.0}


def test_a_run_directorys_steps_and_frames_in_time_order(builder, tmp_path):
    (tmp_path / "steps.jsonl").write_text("".join(json.dumps(step_row(t)) + "\n" for t in (0.0, 0.02, 0.04)))
    video = FrameVideo(tmp_path / "camera.avi", fps=50)
    for t in (0.01, 0.03, 0.05):
        video.write(np.full((16, 16), 128, dtype=np.uint8), t)
    video.close()
    times = (tmp_path / TIMES_FILE).read_text().splitlines()
    (tmp_path / TIMES_FILE).write_text("\n".join(times[:2]) + "\n")  # the last frame's time lost in a crash
    counts = ExportCounts()
    exported = list(run_messages(tmp_path, builder, counts))
    assert (counts.rows, counts.frames, counts.frames_without_time) == (3, 2, 1)
    stamps = [m.time_ns for m in exported]
    assert stamps == sorted(stamps)
    images = [m.time_ns for m in exported if m.topic == "/uvs/camera/image_raw"]
    assert images == [nanoseconds(0.01), nanoseconds(0.03)]
    steps = [m.time_ns for m in exported if m.topic == "/uvs/joint_states"]
    assert steps == [nanoseconds(t) for t in (0.0, 0.02, 0.04)]
    assert [m.time_ns for m in exported if m.topic == "/uvs/features_goal"] == [0]  # the first step only
    assert nanoseconds(1.5e-9) == 2 and nanoseconds(2.4e-9) == 2  # rounded to the nearest ns, not cut


def test_each_message_carries_its_own_column_of_the_row(builder):
    row = {**INTEGRAL_ROW, "q_dot": [0.5, -0.25, 2.0], "error_px": 3.5}
    messages = {m.topic: m.message for m in builder.row(row, first=True)}
    joints = messages["/uvs/joint_states"]
    assert joints.name == ["joint_1", "joint_2", "joint_3"]
    assert joints.position.tolist() == [0, 1, 2] and joints.velocity.tolist() == [0.5, -0.25, 2.0]
    assert messages["/uvs/error_px"].data == 3.5 and messages["/uvs/cond_j_hat"].data == 7
