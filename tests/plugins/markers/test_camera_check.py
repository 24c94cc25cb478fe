"""`uvs camera-check` on a fake camera: opencv_camera replaying a video of synthetic marker frames."""

from __future__ import annotations

import json

import cv2
import numpy as np
from cli import uvs

from uvs_plugins.markers.synthetic import marker_frame, square_corners

ROOT_EXAMPLE = "examples/marker_usb.yaml"


def write_video(path, frames: int) -> list[np.ndarray]:
    """A video of a marker drifting right, its corners (4, 2) per frame returned."""
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 30, (640, 480), False)
    corners = []
    for k in range(frames):
        truth = square_corners((250.0 + 3 * k, 240.0), 120.0, 10.0)
        writer.write(marker_frame((480, 640), {0: truth}))
        corners.append(truth)
    writer.release()
    return corners


def test_camera_check_reports_the_features_rate_and_latency_and_saves_an_overlay(tmp_path):
    video, overlay = tmp_path / "tag.avi", tmp_path / "overlay.png"
    corners = write_video(video, 12)
    result = uvs("camera-check", ROOT_EXAMPLE, "--frames", "12", "--save", str(overlay), "--json",
                 "--set", f"camera.source={video}", "--set", "camera.backend=any")
    assert result.returncode == 0, result.stderr
    summary = json.loads(result.stdout.strip().splitlines()[-1])
    assert summary["frames"] == 12 and summary["complete_frames"] == 12 and summary["points"] == 4
    assert summary["lost_reasons"] == {}
    assert summary["frame_rate_hz"] > 0 and 0 < summary["detect_ms_median"] <= summary["detect_ms_max"]
    np.testing.assert_allclose(np.reshape(summary["last_features"], (4, 2)), corners[-1], atol=0.3)  # JPEG-coded
    picture = cv2.imread(str(overlay))
    assert picture.shape == (480, 640, 3)
    u, v = (int(round(x - 0.5)) for x in corners[-1][0])
    assert tuple(picture[v, u]) == (0, 255, 0)  # the cross on corner 0


def test_camera_check_says_which_points_are_lost(tmp_path):
    video = tmp_path / "empty.avi"
    writer = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"MJPG"), 30, (640, 480), False)
    for _ in range(3):
        writer.write(np.full((480, 640), 90, np.uint8))
    writer.release()
    result = uvs("camera-check", ROOT_EXAMPLE, "--frames", "3", "--save", str(tmp_path / "o.png"),
                 "--set", f"camera.source={video}", "--set", "camera.backend=any")
    assert result.returncode == 0, result.stderr
    assert "0/3 frames with all 4 points" in result.stdout and "3 x marker 0 not found" in result.stdout


def test_camera_check_refuses_a_bad_file_with_the_line(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text((open(ROOT_EXAMPLE).read()).replace("ids: [0]", "ids: [0, 0]"))
    result = uvs("camera-check", str(bad), "--frames", "1")
    assert result.returncode == 2
    assert "features.ids" in result.stderr and "bad.yaml:" in result.stderr
