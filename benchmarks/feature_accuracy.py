"""Centroid accuracy of white_blobs on rendered SAPIEN frames against the true projections of the
dot centres, side by side with a baseline (plain binary centroids: cv2.moments of the
thresholded blob), at camera supersample 1 and 2; then the error against the view's tilt and
distance, next to the perspective shift of a disc's image centroid computed from the true
geometry.

    .venv/bin/python benchmarks/feature_accuracy.py [--poses 30] [--max-tilt-deg 40]

Poses: the paper's desired and start poses plus random starts (seeds 0..poses-3); for the error
against tilt and distance also as many starts from a wider distribution (tilt up to
--max-tilt-deg, camera 0.4-0.9 m from the board).

The perspective shift: a disc seen off its axis projects to an ellipse whose centroid is not the
projection of the disc's centre (the near half of the disc is imaged larger than the far half).
It is computed here as the centroid of the projected rim (a 720-gon, shoelace formula) minus the
projected centre; if the measured error is that shift, `error - shift` is far smaller than the error.
"""

from __future__ import annotations

import argparse
import time

import cv2
import numpy as np
from results_file import write_results

from uvs_core.records import Frame
from uvs_core.resources import Resources
from uvs_plugins.sapien_sim import SapienArm, SapienCamera
from uvs_plugins.sapien_sim.geometry.scenario import (
    PAPER_DESIRED_JOINTS,
    PAPER_START_JOINTS,
    StartDistribution,
    random_start,
    scenario_truth,
)
from uvs_plugins.white_blobs import WhiteBlobs


def binary_centroids(image: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """Baseline: unweighted centroids of Otsu-thresholded components, matched to the nearest true point."""
    _, mask = cv2.threshold(image, 0, 255, cv2.THRESH_BINARY + cv2.THRESH_OTSU)
    count, _, stats, centroids = cv2.connectedComponentsWithStats(mask)
    found = centroids[1:][stats[1:, 4] > 6] + 0.5
    return np.array([found[np.argmin(np.linalg.norm(found - p, axis=1))] for p in reference])


def perspective_shift(cam2world: np.ndarray, K: np.ndarray, centre: np.ndarray, radius: float,
                      board_axes: np.ndarray) -> np.ndarray:
    """Image centroid of the projected disc minus the projection of its centre, (2,) px.

    cam2world : (4, 4) optical frame in world; K : (3, 3); centre : (3,) world, m;
    board_axes : (3, 2), the board's in-plane unit axes in world
    """
    angles = np.linspace(0.0, 2.0 * np.pi, 720, endpoint=False)
    rim = centre + radius * (np.cos(angles)[:, None] * board_axes[:, 0] + np.sin(angles)[:, None] * board_axes[:, 1])

    def project(points):
        cam = (points - cam2world[:3, 3]) @ cam2world[:3, :3]
        uvw = cam @ K.T
        return uvw[:, :2] / uvw[:, 2:]

    u, v = project(rim).T
    cross = u * np.roll(v, -1) - np.roll(u, -1) * v
    area = cross.sum() / 2.0
    centroid = np.array([((u + np.roll(u, -1)) * cross).sum(), ((v + np.roll(v, -1)) * cross).sum()]) / (6.0 * area)
    return centroid - project(centre[None])[0]


def view_geometry(cam2world: np.ndarray, centre: np.ndarray, board_normal: np.ndarray) -> tuple[float, float]:
    """(angle between the line of sight to the dot and the board normal, deg; dot depth, m)."""
    sight = centre - cam2world[:3, 3]
    tilt = np.degrees(np.arccos(abs(sight @ board_normal) / np.linalg.norm(sight)))
    return float(tilt), float(sight @ cam2world[:3, 2])


def measure(supersample: int, joints: list[np.ndarray]) -> dict:
    resources = Resources()
    arm, camera = SapienArm(), SapienCamera(SapienCamera.Config(supersample=supersample))
    arm.connect(resources)
    camera.connect(resources)
    extractor = WhiteBlobs()
    geometry, _ = scenario_truth()
    target, board = geometry.target, geometry.target.board_pose[:3, :3]
    K = camera.intrinsics.matrix
    ours, baseline, render_s, per_dot = [], [], [], []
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
            cam2world = arm.ground_truth().cam2world
            for dot in range(4):
                centre = target.centers_world[dot]
                shift = perspective_shift(cam2world, K, centre, target.radii[dot], board[:, :2])
                tilt, depth = view_geometry(cam2world, centre, board[:, 2])
                per_dot.append((tilt, depth, features.points[dot] - truth[dot], shift))
            baseline.append(np.linalg.norm(binary_centroids(frame.image, truth) - truth, axis=1))
    finally:
        camera.close()
        arm.close()
        resources.close()
    ours, baseline = np.concatenate(ours), np.concatenate(baseline)
    return {"supersample": supersample, "mean": ours.mean(), "max": ours.max(), "base_mean": baseline.mean(),
            "base_max": baseline.max(), "render_ms": 1000 * np.median(render_s), "per_dot": per_dot}


def print_error_against_view(per_dot: list, bins: list[float], key: int, name: str) -> None:
    tilts = np.array([row[key] for row in per_dot])
    errors = np.array([row[2] for row in per_dot])
    shifts = np.array([row[3] for row in per_dot])
    print(f"\n| {name} | dots | error mean px | max | perspective shift mean px | max | "
          f"error - shift mean px | max |")
    print("|---|---|---|---|---|---|---|---|")
    for low, high in zip(bins[:-1], bins[1:], strict=False):
        inside = (tilts >= low) & (tilts < high)
        if not inside.any():
            continue
        e = np.linalg.norm(errors[inside], axis=1)
        p = np.linalg.norm(shifts[inside], axis=1)
        r = np.linalg.norm(errors[inside] - shifts[inside], axis=1)
        print(f"| {low:g}-{high:g} | {inside.sum()} | {e.mean():.4f} | {e.max():.4f} | "
              f"{p.mean():.4f} | {p.max():.4f} | "
              f"{r.mean():.4f} | {r.max():.4f} |")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--poses", type=int, default=30)
    parser.add_argument("--max-tilt-deg", type=float, default=40.0)
    args = parser.parse_args()
    geometry, truth = scenario_truth()
    joints = [PAPER_DESIRED_JOINTS, PAPER_START_JOINTS]
    joints += [random_start(geometry, truth, np.random.default_rng(seed), PAPER_DESIRED_JOINTS)
               for seed in range(args.poses - 2)]
    print(f"{len(joints)} poses x 4 dots: centroid error against the true projection of each dot centre (px)\n")
    print("| supersample | white_blobs mean | max | binary-centroid baseline mean | max | baseline / white_blobs "
          "| render ms (median) |")
    print("|---|---|---|---|---|---|---|")
    results = [measure(supersample, joints) for supersample in (1, 2)]
    for r in results:
        print(f"| {r['supersample']} | {r['mean']:.4f} | {r['max']:.4f} | {r['base_mean']:.4f} | {r['base_max']:.4f} | "
              f"{r['base_mean'] / r['mean']:.1f}x | {r['render_ms']:.1f} |")
    wide = StartDistribution(tilt_deg=args.max_tilt_deg, distance_m=(0.4, 0.9))
    tilted = [random_start(geometry, truth, np.random.default_rng(1000 + seed), PAPER_DESIRED_JOINTS, wide)
              for seed in range(args.poses)]
    per_dot = results[1]["per_dot"] + measure(2, tilted)["per_dot"]
    print(f"\nAnd {len(tilted)} starts tilted up to {args.max_tilt_deg:g} deg, 0.4-0.9 m from the board:")
    print("\nSupersample 2, per dot (both pose sets): error against the angle between the line of sight and "
          "the board normal (deg)")
    print_error_against_view(per_dot, [0, 5, 10, 15, 20, 30, 45, 90], 0, "tilt deg")
    print("\n... and against the dot's depth (m)")
    print_error_against_view(per_dot, [0.0, 0.25, 0.30, 0.35, 0.40, 0.50, 1.0], 1, "depth m")
    errors = np.array([row[2] for row in per_dot]).ravel()
    shifts = np.array([row[3] for row in per_dot]).ravel()
    correlation = float(np.corrcoef(errors, shifts)[0, 1])
    print(f"\ncorrelation of the error's u and v components with the shift's: {correlation:.3f}")
    write_results("feature_accuracy", {"poses": len(joints), "by_supersample": [
        {key: value for key, value in r.items() if key != "per_dot"} for r in results],
        "error_shift_correlation": correlation})


if __name__ == "__main__":
    main()
