"""Measure the SAPIEN plugin: render, physics step and ground-truth times, the scenario's dots in
the image, centroid accuracy and random_start's rejection rate.

    .venv/bin/python benchmarks/sapien_sim_timing.py [--starts 50]
"""

from __future__ import annotations

import argparse
import functools
import os
import time

import cv2
import numpy as np

from uvs_core.resources import Resources
from uvs_plugins.sapien_sim import SapienArm, SapienCamera
from uvs_plugins.sapien_sim.geometry.scenario import PAPER_DESIRED_JOINTS, PAPER_START_JOINTS, random_start


def blob_centroids(image: np.ndarray) -> list[tuple[float, float, int]]:
    """(u, v, area px) of bright blobs, grey-weighted, pixel-centre convention, by area."""
    count, labels, stats, _ = cv2.connectedComponentsWithStats((image > 127).astype(np.uint8))
    found = []
    for i in range(1, count):
        x, y, w, h = stats[i, :4]
        patch = image[max(y - 2, 0):y + h + 2, max(x - 2, 0):x + w + 2].astype(float)
        ys, xs = np.mgrid[max(y - 2, 0):y + h + 2, max(x - 2, 0):x + w + 2]
        weight = np.clip(patch - np.percentile(patch, 5), 0, None)  # minus the board's grey level
        found.append((float((xs * weight).sum() / weight.sum() + 0.5), float((ys * weight).sum() / weight.sum() + 0.5),
                      int(stats[i, 4])))
    return sorted(found, key=lambda b: -b[2])


def per_call_ms(fn, repeats: int) -> str:
    """Wall and process CPU (all threads, lavapipe's included) ms per call."""
    fn()
    wall, cpu = time.perf_counter(), time.process_time()
    for _ in range(repeats):
        fn()
    return (f"{(time.perf_counter() - wall) / repeats * 1e3:.3g} ms wall, "
            f"{(time.process_time() - cpu) / repeats * 1e3:.3g} ms CPU")


def centroid_noise(arm, camera) -> str:
    rng, errors = np.random.default_rng(5), []
    for k in range(30):
        if k % 2:
            q = random_start(arm.world.geometry, arm.world.truth, rng, PAPER_DESIRED_JOINTS)
        else:
            q = PAPER_DESIRED_JOINTS + rng.normal(0, 0.01, 6)
        arm.place(q)
        blobs = blob_centroids(camera.read().image)
        for u, v in arm.ground_truth().features.reshape(-1, 2):
            nearest = min(blobs, key=lambda b: np.hypot(b[0] - u, b[1] - v))
            errors += [nearest[0] - u, nearest[1] - v]
    return f"std {np.std(errors):.4f} px, max {np.max(np.abs(errors)):.4f} px"


def world_with_camera(supersample: int):
    resources = Resources()
    arm = SapienArm()
    arm.connect(resources)
    camera = SapienCamera(SapienCamera.Config(supersample=supersample))
    camera.connect(resources)
    return resources, arm, camera


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--starts", type=int, default=50, help="random starts to sample")
    args = parser.parse_args()
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    for k in (1, 2):
        resources, arm, camera = world_with_camera(k)
        arm.place(PAPER_DESIRED_JOINTS)
        print(f"render, supersample {k}: {per_call_ms(camera.read, 30)} per frame")
        print("  centroid error vs truth over 30 poses (desired +- 0.01 rad, random starts): "
              f"{centroid_noise(arm, camera)}")
        if k == 2:
            print(f"ground_truth(): {per_call_ms(arm.ground_truth, 200)}")
            arm.send_velocity(np.full(6, 0.05))
            steps = round(0.02 * arm.world.config.physics_rate_hz)
            print(f"advance(0.02 s) = {steps} physics steps (PD + gravity comp + step): "
                  f"{per_call_ms(functools.partial(arm.advance, 0.02), 50)}")
            for label, q in (("desired", PAPER_DESIRED_JOINTS), ("start", PAPER_START_JOINTS)):
                arm.place(q)
                gt = arm.ground_truth()
                blobs = blob_centroids(camera.read().image)
                radii = arm.world.truth.dot_radii_px(q)
                print(f"{label}: q = {np.round(q, 6).tolist()}")
                print(f"  true dots (u, v) px: {np.round(gt.features.reshape(-1, 2), 2).tolist()}")
                print(f"  dot radii px: {np.round(radii, 1).tolist()}; blob areas px: {[b[2] for b in blobs]}")
                errors = [min(np.hypot(b[0] - u, b[1] - v) for u, v in gt.features.reshape(-1, 2)) for b in blobs]
                print(f"  centroid error vs truth px: {np.round(errors, 4).tolist()}; "
                      f"cond(J) {np.linalg.cond(gt.jacobian):.0f}")
            stats: dict = {}
            rng = np.random.default_rng(0)
            t = time.perf_counter()
            starts = [random_start(arm.world.geometry, arm.world.truth, rng, PAPER_DESIRED_JOINTS, stats=stats)
                      for _ in range(args.starts)]
            rejected = stats["draws"] - len(starts)
            print(f"random_start: {len(starts)} starts from {stats['draws']} draws, rejected {rejected} "
                  f"({100 * rejected / stats['draws']:.1f}%): {stats}; "
                  f"{(time.perf_counter() - t) / len(starts) * 1e3:.1f} ms each")
        arm.close()
        camera.close()
        resources.close()


if __name__ == "__main__":
    main()
