"""What `RecordLogger` logs for each field of a hand-built record row and for each camera frame,
and how `log_run` feeds a run directory to it, without a simulator or a run: a fake recording
keeps every `log` call with the timelines set when it was made, and each logged value is read
back from the real rerun archetype and checked against the row it came from. Skipped where the
`viewer` extra (rerun-sdk) is absent."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass

import numpy as np
import pytest

rr = pytest.importorskip("rerun", reason="the `viewer` extra (rerun-sdk) is not installed")

from uvs_core.errors import UvsError  # noqa: E402
from uvs_core.viewer import from_run  # noqa: E402
from uvs_core.viewer.logger import DETECTED_COLOR, GOAL_COLOR, PATH_COLOR, RecordLogger  # noqa: E402

ROTATION = [[0.0, -1.0, 0.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]]  # not symmetric: a transpose shows


@dataclass
class Logged:
    entity: str
    times: dict  # timeline: (kind, value) set when it was logged
    archetype: object
    static: bool


class FakeRecording:
    """Keeps each `log` call with the timelines set at the time (`reset_time` clears them)."""

    def __init__(self):
        self.times: dict = {}
        self.logs: list[Logged] = []

    def reset_time(self):
        self.times = {}

    def set_time(self, timeline, *, duration=None, sequence=None):
        assert (duration is None) != (sequence is None), timeline
        self.times[timeline] = ("duration", duration) if sequence is None else ("sequence", sequence)

    def log(self, entity, archetype, static=False):
        self.logs.append(Logged(entity, dict(self.times), archetype, static))

    def at(self, entity, static=False):
        return [entry for entry in self.logs if entry.entity == entity and entry.static == static]


def pose(x: float) -> list[list[float]]:
    return [[*ROTATION[0], x], [*ROTATION[1], 2 * x], [*ROTATION[2], 3 * x], [0.0, 0.0, 0.0, 1.0]]


def make_row(step: int, **fields) -> dict:
    """A row whose every number is distinct from the others (and from its neighbour steps')."""
    row = {"step": step, "t": 0.1 * step, "f": [100.0 + 10 * step, 200.0, 300.0, 400.0 + 10 * step],
           "valid": [True, True], "f_star": [110.0, 210.0, 310.0, 410.0], "q": [0.1 * step, 0.2],
           "u": [0.01, 0.02 * step], "error_px": 20.0 * step, "cond_J_hat": 7.0 + step,
           "feature_age_s": 0.03, "truth": {"error_px": 30.0 * step, "cam2world": pose(0.1 * step)}}
    return {**row, **fields}


def logged(*rows: dict) -> FakeRecording:
    recording = FakeRecording()
    logger = RecordLogger(recording)
    for row in rows:
        logger.row(row)
    return recording


def values(archetype, field: str) -> list:
    return getattr(archetype, field).as_arrow_array().to_pylist()


def rgba(color: tuple[int, int, int]) -> int:
    """A colour as rerun stores it: 0xRRGGBBAA, opaque."""
    red, green, blue = color
    return red << 24 | green << 16 | blue << 8 | 0xFF


def row_time(row: dict) -> dict:
    return {"t": ("duration", pytest.approx(row["t"])), "step": ("sequence", row["step"])}


def test_the_measured_and_true_errors_are_log10_of_their_own_fields_at_the_row_time():
    rows = [make_row(1), make_row(2), make_row(3, error_px=0.5, truth={"error_px": 0.25})]  # under 1 px too
    recording = logged(*rows)
    for name, error in (("measured", lambda r: r["error_px"]), ("true", lambda r: r["truth"]["error_px"])):
        entries = recording.at(f"error/log10_px/{name}")
        assert [e.times for e in entries] == [row_time(r) for r in rows], name
        assert [values(e.archetype, "scalars") for e in entries] == [
            [pytest.approx(math.log10(error(r)))] for r in rows], name


@pytest.mark.parametrize("error", [None, 0.0, -1.0, math.inf])
def test_an_error_with_no_logarithm_is_left_out_not_logged(error):
    recording = logged(make_row(1, error_px=error, truth={"error_px": error, "cam2world": pose(0.1)}))
    assert recording.at("error/log10_px/measured") == [] and recording.at("error/log10_px/true") == []


def test_cond_J_hat_is_logged_from_its_field_at_the_row_time():
    rows = [make_row(1), make_row(2), make_row(3, cond_J_hat=None)]
    entries = logged(*rows).at("jacobian/cond")
    assert [e.times for e in entries] == [row_time(r) for r in rows[:2]]
    assert [values(e.archetype, "scalars") for e in entries] == [[8.0], [9.0]]


def test_joint_angles_and_commands_are_one_series_per_joint_named_once():
    rows = [make_row(1), make_row(2, q=[0.5, None]), make_row(3)]
    recording = logged(*rows)
    for name in ("q", "u"):
        (named,) = recording.at(f"joints/{name}", static=True)
        assert values(named.archetype, "names") == [f"{name}1", f"{name}2"]
        entries = recording.at(f"joints/{name}")
        assert [e.times for e in entries] == [row_time(r) for r in rows]
        for entry, row in zip(entries, rows, strict=True):
            expected = [np.nan if v is None else v for v in row[name]]
            np.testing.assert_allclose(values(entry.archetype, "scalars"), expected)


def test_dots_are_logged_at_the_capture_time_of_their_frame_not_the_row_time():
    rows = [make_row(1, feature_age_s=0.03), make_row(2, feature_age_s=0.05)]
    entries = logged(*rows).at("camera/detected")
    assert [e.times for e in entries] == [
        {"t": ("duration", pytest.approx(r["t"] - r["feature_age_s"])), "step": ("sequence", r["step"])}
        for r in rows]
    for entry, row in zip(entries, rows, strict=True):
        np.testing.assert_allclose(values(entry.archetype, "positions"), np.reshape(row["f"], (-1, 2)))
        assert values(entry.archetype, "labels") == ["1", "2"]
        assert values(entry.archetype, "colors") == [rgba(DETECTED_COLOR)]
        assert values(entry.archetype, "radii") == [3.0]


def test_a_row_without_a_feature_age_logs_no_dots():
    recording = logged(make_row(1, feature_age_s=None))
    assert recording.at("camera/detected") == [] and recording.at("camera/paths") == []


def test_invalid_and_non_finite_dots_are_not_shown_and_keep_their_numbers():
    row = make_row(1, f=[1.0, 2.0, 3.0, 4.0, None, 6.0, 7.0, 8.0], valid=[True, False, True, True])
    (entry,) = logged(row).at("camera/detected")
    assert values(entry.archetype, "positions") == [[1.0, 2.0], [7.0, 8.0]]
    assert values(entry.archetype, "labels") == ["1", "4"]


def test_dots_without_a_validity_list_are_all_shown():
    (entry,) = logged(make_row(1, valid=None)).at("camera/detected")
    assert values(entry.archetype, "labels") == ["1", "2"]


def dot_rows(moves: list[tuple[float, float]], valid=(True, True)) -> list[dict]:
    """One row per (x of dot 1, x of dot 2)."""
    return [make_row(i + 1, f=[x1, 100.0, x2, 200.0], valid=list(valid)) for i, (x1, x2) in enumerate(moves)]


def test_a_path_gets_a_vertex_only_once_its_dot_moved_half_a_pixel():
    rows = dot_rows([(10.0, 50.0), (10.4, 51.0), (10.5, 51.0), (10.9, 51.0)])
    entries = logged(*rows).at("camera/paths")
    # step 1: one vertex each, no strip yet; 2: dot 2 moved 1 px; 3: dot 1 moved 0.5 px; 4: 0.4 px, none
    assert [e.times["step"] for e in entries] == [("sequence", 1), ("sequence", 2), ("sequence", 3)]
    assert values(entries[0].archetype, "strips") == []  # a single vertex is no line yet
    assert values(entries[-1].archetype, "colors") == [rgba(PATH_COLOR)]
    assert values(entries[-1].archetype, "strips") == [[[10.0, 100.0], [10.5, 100.0]],
                                                      [[50.0, 200.0], [51.0, 200.0]]]


def test_an_invalid_dot_adds_no_vertex_to_its_path():
    rows = dot_rows([(10.0, 50.0), (20.0, 60.0)], valid=(True, False))
    strips = values(logged(*rows).at("camera/paths")[-1].archetype, "strips")
    assert strips == [[[10.0, 100.0], [20.0, 100.0]]]  # dot 2 kept its single vertex: no strip


def test_the_goal_is_logged_static_once_and_again_only_when_it_changes():
    moved = [1.0, 2.0, 3.0, 4.0]
    rows = [make_row(1), make_row(2), make_row(3, f_star=moved), make_row(4, f_star=moved)]
    entries = logged(*rows).at("camera/goal", static=True)
    assert len(entries) == 2
    np.testing.assert_allclose(values(entries[0].archetype, "positions"), np.reshape(rows[0]["f_star"], (-1, 2)))
    np.testing.assert_allclose(values(entries[1].archetype, "positions"), np.reshape(moved, (-1, 2)))
    assert values(entries[1].archetype, "labels") == ["1*", "2*"]
    assert values(entries[1].archetype, "colors") == [rgba(GOAL_COLOR)]
    assert values(entries[1].archetype, "radii") == [4.0]


def test_the_camera_pose_is_the_true_rotation_and_translation_at_the_row_time():
    rows = [make_row(1), make_row(2), make_row(3)]
    recording = logged(*rows)
    (axes,) = recording.at("world/camera", static=True)  # once, with the first pose
    assert values(axes.archetype, "axis_length") == [pytest.approx(0.05)]
    entries = recording.at("world/camera")
    assert [e.times for e in entries] == [row_time(r) for r in rows]
    for entry, row in zip(entries, rows, strict=True):
        cam2world = np.asarray(row["truth"]["cam2world"])
        np.testing.assert_allclose(values(entry.archetype, "translation"), [cam2world[:3, 3]])
        (mat3x3,) = values(entry.archetype, "mat3x3")  # column-major
        np.testing.assert_allclose(np.reshape(mat3x3, (3, 3)).T, cam2world[:3, :3])


def test_the_camera_path_gets_a_vertex_per_millimetre_of_motion():
    rows = [make_row(1, truth={"cam2world": pose(x)}) for x in (0.0, 0.0002, 0.001)]
    entries = logged(*rows).at("world/camera_path")
    assert len(entries) == 2  # 0.2 mm x (1, 2, 3) is under a millimetre; 1 mm x (1, 2, 3) is not
    np.testing.assert_allclose(values(entries[-1].archetype, "strips"), [[[0, 0, 0], [0.001, 0.002, 0.003]]])
    assert values(entries[-1].archetype, "colors") == [rgba(PATH_COLOR)]


def test_a_camera_move_of_exactly_a_millimetre_adds_a_vertex():
    def at(x: float) -> dict:
        return {"cam2world": [[1, 0, 0, x], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]}
    entries = logged(make_row(1, truth=at(0.0)), make_row(2, truth=at(0.001))).at("world/camera_path")
    assert len(entries) == 2


def test_a_row_without_a_true_pose_logs_no_camera():
    recording = logged(make_row(1, truth={"error_px": 3.0}), make_row(2, truth=None))
    assert not [e for e in recording.logs if e.entity.startswith("world/")]


def image() -> np.ndarray:
    return np.tile(np.arange(0, 240, 15, dtype=np.uint8), (12, 1))  # 12 x 16 grey


def test_a_frame_is_its_jpeg_at_its_index_and_capture_time_without_the_row_step():
    import cv2
    recording = FakeRecording()
    logger = RecordLogger(recording)
    logger.row(make_row(1))
    logger.frame(7, 0.123, image())
    logger.frame(8, None, image())
    first, unknown = recording.at("camera/image")
    assert first.times == {"t": ("duration", pytest.approx(0.123)), "frame": ("sequence", 7)}
    assert unknown.times == {"frame": ("sequence", 8)}
    assert values(first.archetype, "media_type") == ["image/jpeg"]
    (blob,) = values(first.archetype, "blob")
    decoded = cv2.imdecode(np.frombuffer(bytes(blob), np.uint8), cv2.IMREAD_GRAYSCALE)
    assert decoded.shape == (12, 16) and np.abs(decoded.astype(int) - image()).max() <= 8


def test_a_frame_is_encoded_at_quality_90():
    import cv2
    noise = np.random.default_rng(0).integers(0, 255, (12, 16), dtype=np.uint8)  # quality shows in its size
    recording = FakeRecording()
    RecordLogger(recording).frame(0, 0.0, noise)
    (blob,) = values(recording.at("camera/image")[0].archetype, "blob")
    assert bytes(blob) == cv2.imencode(".jpg", noise, [cv2.IMWRITE_JPEG_QUALITY, 90])[1].tobytes()
    assert bytes(blob) != cv2.imencode(".jpg", noise)[1].tobytes()  # OpenCV's default, 95


def test_a_frame_opencv_cannot_encode_is_an_error_naming_the_frame_and_its_shape(monkeypatch):
    import cv2
    monkeypatch.setattr(cv2, "imencode", lambda *args: (False, None))  # as for an image over JPEG's 65500 px
    with pytest.raises(ValueError, match=r"^frame 3: cannot JPEG-encode an image of shape \(12, 16\)$"):
        RecordLogger(FakeRecording()).frame(3, 0.1, image())


def test_the_row_after_a_frame_is_not_on_the_frame_timeline():
    recording = FakeRecording()
    logger = RecordLogger(recording)
    logger.frame(7, 0.05, image())
    logger.row(make_row(1))
    assert all("frame" not in e.times for e in recording.logs if e.entity != "camera/image")


class CallLogger:
    def __init__(self):
        self.calls: list[tuple] = []

    def row(self, row):
        self.calls.append(("row", row))

    def frame(self, index, t, image):
        self.calls.append(("frame", index, t, image.shape))


def test_log_run_feeds_every_row_then_every_frame_with_its_index_and_time(tmp_path, monkeypatch):
    rows = [make_row(1), make_row(2)]
    (tmp_path / "steps.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    frames = [(0, 0.02, image()), (1, None, image()), (2, 0.06, image())]
    monkeypatch.setattr(from_run, "read_video", lambda run_dir: iter(frames) if run_dir == tmp_path else iter(()))
    logger = CallLogger()
    assert from_run.log_run(tmp_path, logger) == {"rows": 2, "frames": 3, "frames_without_time": 1}
    assert logger.calls == [("row", rows[0]), ("row", rows[1]), ("frame", 0, 0.02, (12, 16)),
                            ("frame", 1, None, (12, 16)), ("frame", 2, 0.06, (12, 16))]


def test_log_run_of_a_directory_without_steps_is_an_error(tmp_path):
    with pytest.raises(UvsError, match="not a run directory"):
        from_run.log_run(tmp_path, CallLogger())


def test_the_default_layout_shows_each_logged_entity_group_in_its_own_view():
    from uvs_core.viewer.logger import blueprint
    layout = blueprint(rr)
    root = layout.root_container
    assert isinstance(root, rr.blueprint.Horizontal) and root.column_shares == [3, 2, 2]
    image, plots, world = root.contents
    assert isinstance(image, rr.blueprint.Spatial2DView) and isinstance(world, rr.blueprint.Spatial3DView)
    assert (image.origin, image.name) == ("camera", "camera: detected (green), goal (red), paths")
    assert (world.origin, world.name) == ("world", "true camera path (simulation)")
    assert isinstance(plots, rr.blueprint.Vertical)
    assert [(type(view), view.origin, view.name) for view in plots.contents] == [
        (rr.blueprint.TimeSeriesView, "error", "feature error, log10 px"),
        (rr.blueprint.TimeSeriesView, "joints/q", "joint angles q, rad"),
        (rr.blueprint.TimeSeriesView, "joints/u", "joint velocity commands u, rad/s"),
        (rr.blueprint.TimeSeriesView, "jacobian", "cond(J_hat)")]
    assert layout.time_panel.timeline == "t" and layout.collapse_panels is False
