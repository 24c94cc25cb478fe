"""Centroid accuracy of white_blobs on rendered SAPIEN frames against the true projections of the
dot centres, side by side with a baseline (plain binary centroids: cv2.moments of the
thresholded blob), at camera supersample 1 and 2.

    .venv/bin/python benchmarks/feature_accuracy.py [--poses 30]

Poses: the paper's desired and start poses plus random starts (seeds 0..poses-3).
"""

from __future__ import annotations

import argparse
import time

import cv2
import numpy as np

from uvs_core.records import Frame
from uvs_core.resources import Resources
from uvs_plugins.sapien_sim import SapienArm, SapienCamera
from uvs_plugins.sapien_sim.scenario import PAPER_DESIRED_JOINTS, PAPER_START_JOINTS, random_start, scenario_truth
from uvs_plugins.white_blobs import WhiteBlobs


def binary_centroids(image: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """Baseline: unweighted centroids of Otsu-thresholded components, matched to the nearest true point."""
    _, mask = cv2.threshold(image, 0, 255, cv2.THRESH_BINARY + cv2.THRESH_OTSU)
    count, _, stats, centroids = cv2.connectedComponentsWithStats(mask)
    found = centroids[1:][stats[1:, 4] > 6] + 0.5
    return np.array([found[np.argmin(np.linalg.norm(found - p, axis=1))] for p in reference])


def measure(supersample: int, joints: list[np.ndarray]) -> dict:
    resources = Resources()
    arm, camera = SapienArm(), SapienCamera(SapienCamera.Config(supersample=supersample))
    arm.connect(resources)
    camera.connect(resources)
    extractor = WhiteBlobs()
    ours, baseline, render_s = [], [], []
    try:
        for q in joints:
            arm.place(q)
            start = time.perf_counter()
            frame = camera.read()
            render_s.append(time.perf_counter() - start)
            truth = arm.ground_truth().features.reshape(-1, 2)
            extractor.reset()
            features = extractor.extract(Frame(frame.image, frame.timestamp, frame.seq))
            assert features.all_valid, features.lost_reason
            ours.append(np.linalg.norm(features.points - truth, axis=1))
            baseline.append(np.linalg.norm(binary_centroids(frame.image, truth) - truth, axis=1))
    finally:
        camera.close()
        arm.close()
        resources.close()
    ours, baseline = np.concatenate(ours), np.concatenate(baseline)
    return {"supersample": supersample, "mean": ours.mean(), "max": ours.max(), "base_mean": baseline.mean(),
            "base_max": baseline.max(), "render_ms": 1000 * np.median(render_s)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--poses", type=int, default=30)
    args = parser.parse_args()
    geometry, truth = scenario_truth()
    joints = [PAPER_DESIRED_JOINTS, PAPER_START_JOINTS]
    joints += [random_start(geometry, truth, np.random.default_rng(seed), PAPER_DESIRED_JOINTS)
               for seed in range(args.poses - 2)]
    print(f"{len(joints)} poses x 4 dots: centroid error against the true projection of each dot centre (px)\n")
    print("| supersample | white_blobs mean | max | binary-centroid baseline mean | max | baseline / white_blobs "
          "| render ms (median) |")
    print("|---|---|---|---|---|---|---|")
    for supersample in (1, 2):
        r = measure(supersample, joints)
        print(f"| {supersample} | {r['mean']:.4f} | {r['max']:.4f} | {r['base_mean']:.4f} | {r['base_max']:.4f} | "
              f"{r['base_mean'] / r['mean']:.1f}x | {r['render_ms']:.1f} |")


if __name__ == "__main__":
    main()
