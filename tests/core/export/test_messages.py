"""Every field the export (ROS 2 messages) and the live view (rerun) carry, checked against the
record row it came from: a made-up row whose values all differ, so that a field carrying
another (cond_J_hat carrying the error, the "true" error carrying the measured one, a stamp off
by the feature age) shows."""

from __future__ import annotations

import math

import numpy as np
import pytest

ROW = {
    "step": 7, "t": 12.345678901, "q": [0.1, -0.2, 0.3, -0.4, 0.5, -0.6], "q_dot": [1.1, 1.2, 1.3, 1.4, 1.5, 1.6],
    "u": [-0.01, 0.02, -0.03, 0.04, -0.05, 0.06], "f": [10.0, 20.0, 30.0, 40.0, None, None, 70.0, 80.0],
    "f_star": [11.0, 21.0, 31.0, 41.0, 51.0, 61.0, 71.0, 81.0], "valid": [True, True, False, True],
    "error_px": 3.25, "cond_J_hat": 42.5, "feature_age_s": 0.045,
    "truth": {"error_px": 2.75, "cam2world": [[0.0, -1.0, 0.0, 0.4], [1.0, 0.0, 0.0, -0.5], [0.0, 0.0, 1.0, 0.6],
                                              [0.0, 0.0, 0.0, 1.0]]},
}


@pytest.fixture(scope="module")
def messages():
    pytest.importorskip("rosbags", reason="the `export` extra is not installed")
    from rosbags.typesys import Stores, get_typestore

    from uvs_core.export.messages import MessageBuilder
    builder = MessageBuilder(get_typestore(Stores.ROS2_JAZZY))
    first = {m.topic: m for m in builder.row(ROW, first=True)}
    later = {m.topic: m for m in builder.row({**ROW, "truth": None}, first=False)}
    return first, later


def stamp(header) -> float:
    return header.stamp.sec + header.stamp.nanosec * 1e-9


def test_every_message_is_stamped_at_the_rows_t(messages):
    first, _ = messages
    assert {m.time_ns for m in first.values()} == {12_345_678_901}
    assert stamp(first["/uvs/joint_states"].message.header) == pytest.approx(12.345678901, abs=1e-9)
    pose = first["/uvs/truth/camera_pose"].message
    assert stamp(pose.header) == pytest.approx(12.345678901, abs=1e-9) and pose.header.frame_id == "world"


def test_joint_states_and_command(messages):
    first, _ = messages
    joints = first["/uvs/joint_states"].message
    assert list(joints.name) == [f"joint_{i}" for i in range(1, 7)]
    np.testing.assert_array_equal(joints.position, ROW["q"])
    np.testing.assert_array_equal(joints.velocity, ROW["q_dot"])
    command = first["/uvs/joint_velocity_command"].message
    np.testing.assert_array_equal(command.data, ROW["u"])
    assert [(d.label, d.size) for d in command.layout.dim] == [("joints", 6)]


def test_features_goal_errors_and_cond(messages):
    first, later = messages
    features = first["/uvs/features"].message
    np.testing.assert_array_equal(features.data, [10, 20, 30, 40, math.nan, math.nan, 70, 80])
    assert [(d.label, d.size, d.stride) for d in features.layout.dim] == [("points", 4, 8), ("uv", 2, 2)]
    np.testing.assert_array_equal(first["/uvs/features_goal"].message.data, ROW["f_star"])
    assert "/uvs/features_goal" not in later  # once, at the first step
    assert first["/uvs/error_px"].message.data == 3.25  # measured
    assert first["/uvs/truth/error_px"].message.data == 2.75  # true, not the measured one
    assert first["/uvs/cond_j_hat"].message.data == 42.5
    assert "/uvs/truth/error_px" not in later and "/uvs/truth/camera_pose" not in later  # no truth, no topic


def test_the_true_camera_pose(messages):
    from uvs_core.export.messages import quaternion
    pose = messages[0]["/uvs/truth/camera_pose"].message.pose
    assert (pose.position.x, pose.position.y, pose.position.z) == (0.4, -0.5, 0.6)
    # a quarter turn about z: (0, 0, sin 45°, cos 45°)
    o = pose.orientation
    assert (o.x, o.y, o.z, o.w) == pytest.approx((0.0, 0.0, math.sqrt(0.5), math.sqrt(0.5)))
    assert quaternion(np.diag([1.0, -1.0, -1.0])) == pytest.approx((1.0, 0.0, 0.0, 0.0))  # half turn about x


def test_an_image_message(messages):
    from rosbags.typesys import Stores, get_typestore

    from uvs_core.export.messages import MessageBuilder
    image = np.arange(2 * 3 * 3, dtype=np.uint8).reshape(2, 3, 3)
    message = MessageBuilder(get_typestore(Stores.ROS2_JAZZY)).image(1_500_000_001, image)
    m = message.message
    assert message.topic == "/uvs/camera/image_raw" and stamp(m.header) == pytest.approx(1.500000001)
    assert (m.header.frame_id, m.height, m.width, m.encoding, m.step) == ("camera_optical", 2, 3, "bgr8", 9)
    np.testing.assert_array_equal(m.data, image.reshape(-1))


class Recording:
    """Stands in for a rerun RecordingStream: what was logged, with the times set then."""

    def __init__(self):
        self.times: dict = {}
        self.logged: list[tuple[str, dict, object]] = []

    def reset_time(self):
        self.times = {}

    def set_time(self, timeline, **value):
        self.times[timeline] = next(iter(value.values()))

    def log(self, entity, archetype, static=False):
        self.logged.append((entity, dict(self.times), archetype))

    def entity(self, name):
        return [(times, archetype) for entity, times, archetype in self.logged if entity == name]


def scalars(archetype) -> list[float]:
    return [float(v) for v in archetype.scalars.as_arrow_array().to_pylist()]


def test_the_view_logs_each_field_of_the_row_at_its_time():
    pytest.importorskip("rerun", reason="the `viewer` extra is not installed")
    from uvs_core.viewer.logger import RecordLogger
    recording = Recording()
    RecordLogger(recording).row(ROW)
    at_row = {"t": ROW["t"], "step": 7}
    (times, measured), = recording.entity("error/log10_px/measured")
    assert times == at_row and scalars(measured) == pytest.approx([math.log10(3.25)])
    (times, true), = recording.entity("error/log10_px/true")
    assert times == at_row and scalars(true) == pytest.approx([math.log10(2.75)])
    (times, cond), = recording.entity("jacobian/cond")
    assert times == at_row and scalars(cond) == [42.5]
    q = [a for times, a in recording.entity("joints/q") if hasattr(a, "scalars") and a.scalars is not None]
    u = [a for times, a in recording.entity("joints/u") if hasattr(a, "scalars") and a.scalars is not None]
    assert scalars(q[0]) == pytest.approx(ROW["q"]) and scalars(u[0]) == pytest.approx(ROW["u"])
    # the dots at the capture time of their frame (t - feature_age_s), the lost one left out
    (times, detected), = recording.entity("camera/detected")
    assert times == {"t": pytest.approx(ROW["t"] - 0.045), "step": 7}
    assert detected.positions.as_arrow_array().to_pylist() == [[10, 20], [30, 40], [70, 80]]
    assert [str(x) for x in detected.labels.as_arrow_array().to_pylist()] == ["1", "2", "4"]
    (_, goal), = recording.entity("camera/goal")
    assert goal.positions.as_arrow_array().to_pylist() == [[11, 21], [31, 41], [51, 61], [71, 81]]
    transforms = [a for _, a in recording.entity("world/camera") if type(a).__name__ == "Transform3D"]
    assert transforms[0].translation.as_arrow_array().to_pylist() == [pytest.approx([0.4, -0.5, 0.6])]
