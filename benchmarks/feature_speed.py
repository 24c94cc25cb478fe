"""Tracking speed of white_blobs: windows around the predicted dots against a search of the full
frame, side by side on the same rendered SAPIEN frames, with the centroid error of both against
the true projections of the dot centres.

    .venv/bin/python benchmarks/feature_speed.py [--poses 30] [--frames 10] [--supersample 2]

Poses: the paper's desired and start poses plus random starts (seeds 0..poses-3), most of them
tilted. At each pose the arm steps `frames` times a small way toward the desired pose (the dots
move ~0.5-2 px a frame, as while servoing); the first frame of each pose acquires the dots (a full
search in both extractors, not timed), the others are tracking frames. Timed two ways, each the
fastest of --repeats passes: "interleaved", the two extractors one after the other on each frame,
so machine load falls on both alike but each finds the caches cold from the other (the
conservative number); "alone", each extractor in a pass of its own, as in a run. The ratio is the
number to compare across machines.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from results_file import write_results

from uvs_core.records import Frame
from uvs_core.resources import Resources
from uvs_plugins.sapien_sim import SapienArm, SapienCamera
from uvs_plugins.sapien_sim.geometry.scenario import (
    PAPER_DESIRED_JOINTS,
    PAPER_START_JOINTS,
    random_start,
    scenario_truth,
)
from uvs_plugins.white_blobs import WhiteBlobs

STEP_FRACTION = 0.004  # of the way to the desired joints per frame


def start_joints(poses: int) -> list[np.ndarray]:
    geometry, truth = scenario_truth()
    joints = [PAPER_DESIRED_JOINTS, PAPER_START_JOINTS]
    return joints + [random_start(geometry, truth, np.random.default_rng(seed), PAPER_DESIRED_JOINTS)
                     for seed in range(poses - 2)]


def render_sequences(starts: list[np.ndarray], frames: int,
                     supersample: int) -> list[list[tuple[np.ndarray, np.ndarray]]]:
    """Per start pose, `frames` (image, true features (4, 2)) pairs along a small joint motion."""
    resources = Resources()
    arm, camera = SapienArm(), SapienCamera(SapienCamera.Config(supersample=supersample))
    arm.connect(resources)
    camera.connect(resources)
    sequences = []
    try:
        for q0 in starts:
            step = STEP_FRACTION * (np.asarray(PAPER_DESIRED_JOINTS) - q0)
            if not np.any(step):  # at the desired pose: a small turn of the last joints
                step = np.r_[np.zeros(3), 0.002, 0.002, 0.004]
            sequence = []
            for k in range(frames):
                arm.place(q0 + k * step)
                sequence.append((camera.read().image, arm.ground_truth().features.reshape(-1, 2)))
            sequences.append(sequence)
    finally:
        camera.close()
        arm.close()
        resources.close()
    return sequences


def run(sequences, interleaved: bool, frame_period_s: float = 1 / 30) -> dict:
    """Time both extractors over all frames: one after the other on every frame (`interleaved`:
    each finds the caches as the other left them), or each in a pass of its own (as in a run,
    where only one extractor works on the frames)."""
    extractors = {"windows": WhiteBlobs(WhiteBlobs.Config(track_in_windows=True)),
                  "full": WhiteBlobs(WhiteBlobs.Config(track_in_windows=False))}
    seconds = {name: [] for name in extractors}
    errors = {name: [] for name in extractors}
    searches = []
    passes = [list(extractors.items())] if interleaved else [[item] for item in extractors.items()]
    for group in passes:
        seq = 0
        for sequence in sequences:
            for _, extractor in group:
                extractor.reset()
            for k, (image, truth) in enumerate(sequence):
                frame = Frame(image, seq * frame_period_s, seq)
                seq += 1
                for name, extractor in group:
                    start = time.perf_counter()
                    features = extractor.extract(frame)
                    elapsed = time.perf_counter() - start
                    assert features.all_valid, (name, features.lost_reason)
                    errors[name].append(np.linalg.norm(features.points - truth, axis=1))
                    if k > 0:  # tracking frames only; the first acquires
                        seconds[name].append(elapsed)
                        if name == "windows":
                            searches.append(extractor.diagnostics().search)
    result = {}
    for name in extractors:
        times, error = np.array(seconds[name]) * 1e3, np.concatenate(errors[name])
        result[name] = {"median_ms": float(np.median(times)), "mean_ms": float(times.mean()),
                        "mean_px": float(error.mean()), "max_px": float(error.max())}
    result["windowed_share"] = searches.count("windows") / len(searches)
    result["tracking_frames"] = len(searches)
    result["full_over_windows_median"] = result["full"]["median_ms"] / result["windows"]["median_ms"]
    return result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--poses", type=int, default=30)
    parser.add_argument("--frames", type=int, default=10, help="frames per pose (the first acquires)")
    parser.add_argument("--supersample", type=int, default=2)
    parser.add_argument("--repeats", type=int, default=5, help="passes over the frames; the fastest is reported")
    args = parser.parse_args()
    sequences = render_sequences(start_joints(args.poses), args.frames, args.supersample)
    results = {}
    for mode, interleaved in (("interleaved", True), ("alone", False)):
        passes = [run(sequences, interleaved) for _ in range(args.repeats)]
        results[mode] = min(passes, key=lambda r: r["windows"]["median_ms"] + r["full"]["median_ms"])
    print(f"{args.poses} poses x {args.frames - 1} tracking frames ({results['alone']['tracking_frames']}), 4 dots, "
          f"640x480, supersample {args.supersample}; {results['alone']['windowed_share']:.0%} of tracking frames "
          f"served by the windows\n")
    print("| search | timed | ms/frame median | mean | error mean px | max px |")
    print("|---|---|---|---|---|---|")
    for mode, result in results.items():
        for name, r in (("windows", result["windows"]), ("full frame", result["full"])):
            print(f"| {name} | {mode} | {r['median_ms']:.3f} | {r['mean_ms']:.3f} | {r['mean_px']:.4f} | "
                  f"{r['max_px']:.4f} |")
    for mode, result in results.items():
        print(f"\n{mode}: full / windows {result['full_over_windows_median']:.1f}x (median)", end="")
    print()
    write_results("feature_speed", results)

if __name__ == "__main__":
    main()
