"""`uvs camera-check FILE`: a pipeline's camera and feature extractor alone, no arm: the features
found on each frame, a frame saved with them drawn on it, the frame rate and detection time."""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import cv2
import numpy as np

HELP = "show what a pipeline's feature extractor finds on its camera (no arm is touched)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("file", type=Path, help="pipeline YAML; its camera and features blocks are used")
    parser.add_argument("--frames", type=int, default=100, help="frames to read (default 100)")
    parser.add_argument("--save", type=Path, default=Path("camera_check.png"), metavar="FILE.png",
                        help="the last frame with the features drawn on it (default camera_check.png)")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", dest="overrides",
                        help="override an option of the file, as for `uvs run`")
    parser.add_argument("--json", action="store_true", help="print the summary as one JSON line")


def overlay(image: np.ndarray, f: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """The frame as BGR with each valid point a green cross numbered from 1, lost ones listed red."""
    grey = image if image.ndim == 2 else cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
    picture = cv2.cvtColor(grey.astype(np.uint8), cv2.COLOR_GRAY2BGR)
    for index, ((u, v), ok) in enumerate(zip(f.reshape(-1, 2), valid, strict=True)):
        if ok:
            centre = (int(round(u - 0.5)), int(round(v - 0.5)))
            cv2.drawMarker(picture, centre, (0, 255, 0), cv2.MARKER_CROSS, 12, 1)
            cv2.putText(picture, str(index + 1), (centre[0] + 5, centre[1] - 5), cv2.FONT_HERSHEY_SIMPLEX, 0.4,
                        (0, 255, 0), 1)
    lost = [str(i + 1) for i, ok in enumerate(valid) if not ok]
    if lost:
        cv2.putText(picture, "lost: " + " ".join(lost), (8, 18), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (0, 0, 255), 1)
    return picture


def check(camera, features, frames: int, save: Path) -> dict:
    """Read `frames` frames from the connected camera, extract features from each; the summary."""
    read_s, extract_s, complete, reasons = [], [], 0, {}
    last = None
    started = time.perf_counter()
    for _ in range(frames):
        t0 = time.perf_counter()
        frame = camera.read()
        t1 = time.perf_counter()
        found = features.extract(frame)
        extract_s.append(time.perf_counter() - t1)
        read_s.append(t1 - t0)
        complete += int(found.all_valid)
        if found.lost_reason:
            reasons[found.lost_reason] = reasons.get(found.lost_reason, 0) + 1
        last = (frame, found)
    elapsed = time.perf_counter() - started
    if last is not None:
        save.parent.mkdir(parents=True, exist_ok=True)
        cv2.imwrite(str(save), overlay(np.asarray(last[0].image), last[1].f, last[1].valid))
    ms = lambda values: round(1e3 * float(np.median(values)), 3) if values else None  # noqa: E731
    return {"frames": frames, "complete_frames": complete, "points": int(features.n_points),
            "frame_rate_hz": round(frames / elapsed, 2) if elapsed > 0 else None,
            "read_ms_median": ms(read_s), "detect_ms_median": ms(extract_s),
            "detect_ms_max": round(1e3 * max(extract_s), 3) if extract_s else None,
            "last_features": [None if not np.isfinite(x) else round(float(x), 3) for x in last[1].f] if last else [],
            "lost_reasons": reasons, "overlay": str(save)}


def run(args: argparse.Namespace) -> int:
    """Errors (a bad file, a camera that does not open) propagate to `uvs`, which reports them."""
    from uvs_core.config import load_pipeline
    from uvs_core.errors import ExitCode, UvsError
    from uvs_core.host import PluginHost
    from uvs_core.resources import Resources
    from uvs_core.stages import CameraDriver, FeatureExtractor, as_kind

    if args.frames < 1:
        raise UvsError("camera-check: --frames must be at least 1")
    pipeline = load_pipeline(args.file, PluginHost(), args.overrides)
    camera = as_kind(pipeline.stage_classes["camera"](pipeline.stage_configs["camera"]), CameraDriver)
    features = as_kind(pipeline.stage_classes["features"](pipeline.stage_configs["features"]), FeatureExtractor)
    camera.connect(Resources())
    try:
        summary = check(camera, features, args.frames, args.save)
    finally:
        camera.close()
    if args.json:
        print(json.dumps(summary))
    else:
        print(f"{summary['complete_frames']}/{summary['frames']} frames with all {summary['points']} points; "
              f"{summary['frame_rate_hz']} frames/s; detection median {summary['detect_ms_median']} ms "
              f"(max {summary['detect_ms_max']} ms); read median {summary['read_ms_median']} ms")
        for reason, count in summary["lost_reasons"].items():
            print(f"  {count} x {reason}")
        print(f"overlay: {summary['overlay']}")
    return int(ExitCode.OK)
