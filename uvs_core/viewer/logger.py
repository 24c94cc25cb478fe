"""What a run looks like in rerun: each record row (a steps.jsonl object) and each camera frame
as rerun entities. The live view and `uvs view RUN_DIR` both feed this one class, so the two
give the same recording.

Timelines: `t` (the pipeline clock, s: simulated time in lockstep) on everything, `step` on
what a row logs, `frame` (index in the run's frames) on images. The dots are logged at the
capture time of the frame they were measured in (row t - feature_age_s), so they sit on the
image they came from.

    camera/image            the frame (JPEG)           camera/detected   the dots of the row's f
    camera/goal             f* (static)                camera/paths      each dot's image path
    error/log10_px/measured log10 ||f* - f|| px        error/log10_px/true   same, ground truth
    joints/q, joints/u      joint angles rad, commands sent rad/s (one series per joint)
    jacobian/cond           cond(J_hat)
    world/camera            the true optical-frame pose; world/camera_path its path (simulation)
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from . import import_rerun

DETECTED_COLOR, GOAL_COLOR, PATH_COLOR = (60, 220, 60), (230, 50, 50), (250, 200, 40)
PATH_STEP_PX = 0.5  # a path gets a new vertex once its dot moved this far: bounded data per dot
CAMERA_PATH_STEP_M = 0.001
JPEG_QUALITY = 90


def blueprint(rr: Any) -> Any:
    """The viewer's default layout: the image left, the plots in the middle, the 3-D path right."""
    rrb = rr.blueprint
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial2DView(origin="camera", name="camera: detected (green), goal (red), paths"),
            rrb.Vertical(
                rrb.TimeSeriesView(origin="error", name="feature error, log10 px"),
                rrb.TimeSeriesView(origin="joints/q", name="joint angles q, rad"),
                rrb.TimeSeriesView(origin="joints/u", name="joint velocity commands u, rad/s"),
                rrb.TimeSeriesView(origin="jacobian", name="cond(J_hat)"),
            ),
            rrb.Spatial3DView(origin="world", name="true camera path (simulation)"),
            column_shares=[3, 2, 2],
        ),
        rrb.TimePanel(timeline="t"),
        collapse_panels=False,
    )


def _vector(values: Any) -> np.ndarray:
    """A record list (None for non-finite) as floats (NaN)."""
    return np.array([np.nan if v is None else v for v in values], dtype=float)


def _log10(value: Any) -> float | None:
    return math.log10(value) if isinstance(value, (int, float)) and value > 0 and math.isfinite(value) else None


class RecordLogger:
    """Logs rows and frames to one rerun RecordingStream, in order (rows oldest first)."""

    def __init__(self, recording: Any):
        self.rr = import_rerun()
        self.recording = recording
        self._goal: list[float] | None = None
        self._paths: list[list[tuple[float, float]]] = []
        self._camera_path: list[list[float]] = []
        self._series_named = False

    def _at(self, t: float | None, **sequences: int) -> None:
        self.recording.reset_time()  # a timeline set for the previous item must not stick to this one
        if t is not None:
            self.recording.set_time("t", duration=t)
        for timeline, value in sequences.items():
            self.recording.set_time(timeline, sequence=value)

    def row(self, row: dict) -> None:
        rr, rec = self.rr, self.recording
        self._at(row["t"], step=row["step"])
        for name, value in (("measured", row.get("error_px")), ("true", (row.get("truth") or {}).get("error_px"))):
            log10 = _log10(value)
            if log10 is not None:
                rec.log(f"error/log10_px/{name}", rr.Scalars([log10]))
        for name in ("q", "u"):
            values = _vector(row[name])
            if not self._series_named:
                rec.log(f"joints/{name}", rr.SeriesLines(names=[f"{name}{i + 1}" for i in range(values.size)]),
                        static=True)
            rec.log(f"joints/{name}", rr.Scalars(values))
        self._series_named = True
        if row.get("cond_J_hat") is not None:
            rec.log("jacobian/cond", rr.Scalars([row["cond_J_hat"]]))
        if row.get("truth"):
            self._truth(row["truth"])
        if row.get("f_star") is not None and row["f_star"] != self._goal:
            self._goal = row["f_star"]
            points = _vector(row["f_star"]).reshape(-1, 2)
            rec.log("camera/goal", rr.Points2D(points, colors=GOAL_COLOR, radii=4.0,
                                               labels=[f"{i + 1}*" for i in range(len(points))]), static=True)
        if row.get("feature_age_s") is not None:
            self._at(row["t"] - row["feature_age_s"], step=row["step"])
            self._dots(_vector(row["f"]).reshape(-1, 2), row.get("valid"))

    def _dots(self, points: np.ndarray, valid: list | None) -> None:
        rr, rec = self.rr, self.recording
        seen = np.isfinite(points).all(axis=1) & (np.asarray(valid, bool) if valid is not None else True)
        labels = [str(i + 1) for i in range(len(points))]
        rec.log("camera/detected", rr.Points2D(points[seen], colors=DETECTED_COLOR, radii=3.0,
                                               labels=[label for label, ok in zip(labels, seen, strict=False) if ok]))
        if len(self._paths) != len(points):
            self._paths = [[] for _ in points]
        grew = False
        for path, point, ok in zip(self._paths, points, seen, strict=False):
            if ok and (not path or math.dist(path[-1], point) >= PATH_STEP_PX):
                path.append((float(point[0]), float(point[1])))
                grew = True
        if grew:
            rec.log("camera/paths", rr.LineStrips2D([p for p in self._paths if len(p) > 1], colors=PATH_COLOR))

    def _truth(self, truth: dict) -> None:
        rr, rec = self.rr, self.recording
        pose = truth.get("cam2world")
        if pose is None:
            return
        pose = np.asarray(pose, dtype=float)
        if not self._camera_path:
            rec.log("world/camera", rr.TransformAxes3D(0.05), static=True)
        rec.log("world/camera", rr.Transform3D(translation=pose[:3, 3], mat3x3=pose[:3, :3]))
        position = pose[:3, 3].tolist()
        if not self._camera_path or math.dist(self._camera_path[-1], position) >= CAMERA_PATH_STEP_M:
            self._camera_path.append(position)
            rec.log("world/camera_path", rr.LineStrips3D([self._camera_path], colors=PATH_COLOR))

    def frame(self, index: int, t: float | None, image: np.ndarray) -> None:
        """One camera frame: index in the run's frames, capture time (None when unknown), grey or
        BGR uint8 image."""
        import cv2
        ok, jpeg = cv2.imencode(".jpg", image, [cv2.IMWRITE_JPEG_QUALITY, JPEG_QUALITY])
        if not ok:
            raise ValueError(f"frame {index}: cannot JPEG-encode an image of shape {image.shape}")
        self._at(t, frame=index)
        self.recording.log("camera/image", self.rr.EncodedImage(contents=jpeg.tobytes(), media_type="image/jpeg"))
