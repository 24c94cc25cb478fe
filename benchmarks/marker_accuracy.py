"""Corner accuracy of the markers extractor on rendered SAPIEN frames against the true corners,
beside white_blobs' centroid error on the same poses, and the markers extractor's time per frame
with its tracking window against a search of the full frame.

    .venv/bin/python benchmarks/marker_accuracy.py [--poses 20] [--frames 5]

Poses: the paper's desired and start poses plus random starts (seeds 0..poses-3, the default
start distribution: 0.6-0.85 m, tilt up to 10 deg, any roll), and as many from a wider one (tilt
up to 25 deg, 0.4-0.9 m). At each pose the arm steps `frames` times a small way toward the
desired pose, as while servoing. The marker world (target: marker, a 0.10 m AprilTag 36h11 whose
corners are where the dots' centres are) is rendered at supersample 4 and 2, the dot world at
its usual 2. Timing: each extractor in a pass of its own over the supersample-4 frames, the
fastest of --repeats passes; the first frame of a pose acquires (a full search in both).
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np
from results_file import write_results

from uvs_core.records import Frame
from uvs_core.resources import Resources
from uvs_plugins.markers import Markers
from uvs_plugins.sapien_sim import SapienArm, SapienCamera
from uvs_plugins.sapien_sim.geometry.scenario import (
    PAPER_DESIRED_JOINTS,
    PAPER_START_JOINTS,
    StartDistribution,
    random_start,
    scenario_truth,
)
from uvs_plugins.white_blobs import WhiteBlobs

STEP_FRACTION = 0.004
WIDE = StartDistribution(tilt_deg=25.0, distance_m=(0.4, 0.9), margin_px=20.0)


def start_joints(poses: int) -> list[np.ndarray]:
    geometry, truth = scenario_truth()
    joints = [PAPER_DESIRED_JOINTS, PAPER_START_JOINTS]
    joints += [random_start(geometry, truth, np.random.default_rng(s), PAPER_DESIRED_JOINTS) for s in range(poses - 2)]
    return joints + [random_start(geometry, truth, np.random.default_rng(1000 + s), PAPER_DESIRED_JOINTS, WIDE)
                     for s in range(poses)]


def render(starts, frames: int, target: str, supersample: int):
    """Per start pose, `frames` (image, true points (4, 2), depth m, tilt deg) along a small motion."""
    resources = Resources()
    world = {"target": target, "marker": {"yaw_deg": 8.0}} if target == "marker" else {}
    arm = SapienArm(SapienArm.Config(world=world))
    camera = SapienCamera(SapienCamera.Config(supersample=supersample))
    arm.connect(resources)
    camera.connect(resources)
    sequences = []
    try:
        for q0 in starts:
            step = STEP_FRACTION * (np.asarray(PAPER_DESIRED_JOINTS) - q0)
            if not np.any(step):
                step = np.r_[np.zeros(3), 0.002, 0.002, 0.004]
            sequence = []
            for k in range(frames):
                arm.place(q0 + k * step)
                truth = arm.ground_truth()
                axis, normal = truth.cam2world[:3, 2], arm.world.geometry.board_pose[:3, 2]
                tilt = math.degrees(math.acos(min(1.0, abs(float(axis @ normal)))))
                sequence.append((camera.read().image, truth.features.reshape(-1, 2),
                                 float(np.mean(truth.extra["depths_m"])), tilt))
            sequences.append(sequence)
    finally:
        camera.close()
        arm.close()
        resources.close()
    return sequences


def errors_of(extractor, sequences) -> tuple[list[float], list[tuple[float, float]], int]:
    """Point errors px (every valid point), the (depth, tilt) of each, and the points lost."""
    errors, where, lost = [], [], 0
    for sequence in sequences:
        extractor.reset()
        for seq, (image, truth, depth, tilt) in enumerate(sequence, 1):
            features = extractor.extract(Frame(image=image, timestamp=0.02 * seq, seq=seq))
            lost += int((~features.valid).sum())
            for ok, point, true in zip(features.valid, features.points, truth, strict=True):
                if ok:
                    errors.append(float(np.linalg.norm(point - true)))
                    where.append((depth, tilt))
    return errors, where, lost


def stats(errors) -> dict:
    e = np.asarray(errors)
    return {"points": int(e.size), "mean_px": round(float(e.mean()), 4) if e.size else None,
            "max_px": round(float(e.max()), 4) if e.size else None}


def binned(errors, where) -> dict:
    e, w = np.asarray(errors), np.asarray(where)
    out = {}
    for name, column, edges in (("depth_m", 0, (0.35, 0.5, 0.7, 0.95)), ("tilt_deg", 1, (0, 5, 10, 15, 25, 35))):
        for lo, hi in zip(edges[:-1], edges[1:], strict=True):
            mask = (w[:, column] >= lo) & (w[:, column] < hi)
            if mask.any():
                out[f"{name} {lo}-{hi}"] = stats(e[mask])
    return out


def timing(sequences, repeats: int) -> dict:
    out = {}
    for name, windows in (("windows", True), ("full", False)):
        best = []
        for _ in range(repeats):
            extractor, seconds, searches = Markers(Markers.Config(track_in_windows=windows)), [], []
            for sequence in sequences:
                extractor.reset()
                for seq, (image, *_rest) in enumerate(sequence, 1):
                    frame = Frame(image=image, timestamp=0.02 * seq, seq=seq)
                    t0 = time.perf_counter()
                    extractor.extract(frame)
                    if seq > 1:
                        seconds.append(time.perf_counter() - t0)
                        searches.append(extractor.diagnostics().search)
            best.append((float(np.median(seconds)), searches.count("windows") / len(searches)))
        median, share = min(best)
        out[name] = {"ms_per_frame_median": round(1e3 * median, 4), "tracking_frames_served_by_window": share}
    out["full_over_windows"] = round(out["full"]["ms_per_frame_median"] / out["windows"]["ms_per_frame_median"], 2)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--poses", type=int, default=20)
    parser.add_argument("--frames", type=int, default=5)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    starts = start_joints(args.poses)
    results: dict = {"poses": len(starts), "frames_per_pose": args.frames}
    for label, target, k, extractor in (("markers supersample 4", "marker", 4, Markers()),
                                        ("markers supersample 2", "marker", 2, Markers()),
                                        ("white_blobs supersample 2", "dots", 2, WhiteBlobs())):
        sequences = render(starts, args.frames, target, k)
        errors, where, lost = errors_of(extractor, sequences)
        results[label] = {**stats(errors), "lost_points": lost, "bins": binned(errors, where)}
        print(label, results[label]["mean_px"], results[label]["max_px"], "lost", lost, flush=True)
        if k == 4:
            results["markers timing (supersample 4 frames)"] = timing(sequences, args.repeats)
            print(results["markers timing (supersample 4 frames)"], flush=True)
    write_results("marker_accuracy", results)


if __name__ == "__main__":
    main()
