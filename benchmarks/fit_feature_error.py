"""Fit the projection backend's measurement-error model to rendered frames.

Renders sapien_camera frames (640x480, supersample 2) at seeded poses of a wide start
distribution and at poses a converging arm passes through (the fast pipeline of
benchmarks/suites/agreement.yaml in closed loop on the projection backend, wide seeds from 1000 on,
held out from the agreement's; steps drawn uniformly, so mostly near the goal, where a trial spends
its time), runs white_blobs on each (afresh: reset first), and compares every dot's centroid
with what projected_camera predicts without noise (the projected disc's area centroid,
plugins/projected_sim/optics.py). Each pose has a partner moved so that the dots shift by
0.02-2 px: how the error of one dot changes with its sub-pixel position sets the correlation
length of the noise field.

Model (per dot, per image axis), with r the dot's apparent radius (px), t its tilt (rad) and
rho its distance from the principal point (px), e_rho the unit vector away from it:

    bias  = (b0 + b1 rho / 100 + b2 sin t) e_rho          (least squares on the residuals)
    sigma = exp(s0 + s1 log(r / 10) + s2 sin t)            (regression of log residual^2)
    noise = sigma(r, t) g(u, v)                            g: a unit-variance Gaussian random field
                                                           of the dot's position, correlation
                                                           exp(-d^2 / (2 l^2)) at a distance d px

Writes plugins/projected_sim/feature_error.json (the parameters) and
benchmarks/results/feature_error.json (the fit's data summary and residuals).

    .venv/bin/python benchmarks/fit_feature_error.py [--poses 150] [--loop-trials 10 --loop-poses 15]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import tempfile
import time
from pathlib import Path

import numpy as np
from results_file import write_results

from uvs_core.bench.agreement import world_trials
from uvs_core.bench.trials import run_trial
from uvs_core.host import PluginHost
from uvs_core.resources import Resources
from uvs_plugins.projected_sim.error_model import FeatureErrorModel, dot_descriptors
from uvs_plugins.projected_sim.optics import dot_images
from uvs_plugins.sapien_sim import SapienArm, SapienCamera
from uvs_plugins.sapien_sim.geometry.scenario import PAPER_DESIRED_JOINTS, StartDistribution, random_start
from uvs_plugins.white_blobs import WhiteBlobs

MODEL_FILE = Path(__file__).resolve().parent.parent / "plugins" / "projected_sim" / "feature_error.json"
AGREEMENT_SUITE = Path(__file__).resolve().parent / "suites" / "agreement.yaml"
LOOP_FIRST_SEED = 1000  # the closed-loop poses' trials: not the agreement's seeds (0-49), which check the fit
POSES = StartDistribution(roll_deg=(-120, 120), tilt_deg=30, lateral_m=0.12, distance_m=(0.35, 1.0), margin_px=10)


def measure(arm, camera, extractor, q: np.ndarray) -> dict | None:
    """One rendered frame at q: per dot, the measured centroid, the prediction and its descriptors."""
    arm.place(q)
    frame = camera.read()
    extractor.reset()
    features = extractor.extract(frame)
    world = arm.world
    images = dot_images(world.truth, world.joint_positions())
    if not features.all_valid:
        return None
    return {"measured": features.points.copy(), "predicted": images.centroid.copy(),
            "descriptors": dot_descriptors(images, world.intrinsics)}


def partner(arm, q: np.ndarray, rng: np.random.Generator) -> tuple[np.ndarray, float]:
    """q moved in a random direction so that the dots move by d px, d log-uniform in [0.02, 2]."""
    shift = float(np.exp(rng.uniform(np.log(0.02), np.log(2.0))))
    direction = rng.normal(size=q.size)
    motion = arm.true_jacobian(q) @ direction
    return q + direction * shift / np.abs(motion.reshape(-1, 2)).max(), shift


def loop_poses(trials: int, per_trial: int, rng: np.random.Generator) -> list[np.ndarray]:
    """Joint states of closed-loop projected trials of the fast pipeline, per_trial from each, drawn
    uniformly over its control steps. The trials measure exact centroids (error_model: none), so
    that the poses, and with them the fit, do not depend on the model being fitted."""
    poses = []
    with tempfile.TemporaryDirectory() as runs:
        planned = world_trials(AGREEMENT_SUITE, PluginHost(), "projected", LOOP_FIRST_SEED + trials, ["fast"],
                               Path(runs))
        for trial in planned[LOOP_FIRST_SEED:]:
            row = run_trial(dataclasses.replace(trial, keep_run="all",
                                                overrides=(*trial.overrides, "camera.error_model=none")))
            steps = (Path(row["run_dir"]) / "steps.jsonl").read_text(encoding="utf-8").splitlines()
            for index in rng.choice(len(steps), size=min(per_trial, len(steps)), replace=False):
                poses.append(np.asarray(json.loads(steps[index])["q"], float))
    return poses


def gather(poses: int, looped: list[np.ndarray], seed: int) -> dict:
    resources = Resources()
    arm, camera, extractor = SapienArm(), SapienCamera(), WhiteBlobs()
    arm.connect(resources)
    camera.connect(resources)
    rng = np.random.default_rng(seed)
    rows, pairs, renders, lost = [], [], 0, 0
    started = time.perf_counter()
    try:
        wide = [random_start(arm.world.geometry, arm.world.truth, rng, PAPER_DESIRED_JOINTS, POSES)
                for _ in range(poses)]
        for source, q in [("wide", q) for q in wide] + [("loop", q) for q in looped]:
            q2, _ = partner(arm, q, rng)
            first, second = measure(arm, camera, extractor, q), measure(arm, camera, extractor, q2)
            renders += 2
            if first is None or second is None:
                lost += 1
                continue
            rows.append({**first, "source": source})
            pairs.append((first, second))
    finally:
        camera.close()
        arm.close()
        resources.close()
    return {"rows": rows, "pairs": pairs, "renders": renders, "lost": lost,
            "render_s": time.perf_counter() - started}


def as_arrays(rows: list[dict]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(residuals (k, 2), predicted (k, 2), descriptors (k, 3)) over every dot of every row."""
    residual = np.concatenate([r["measured"] - r["predicted"] for r in rows])
    predicted = np.concatenate([r["predicted"] for r in rows])
    descriptors = np.concatenate([r["descriptors"] for r in rows])
    return residual, predicted, descriptors


def pair_correlation(pairs: list, model: FeatureErrorModel, bins: np.ndarray) -> list[dict]:
    """Correlation of the bias-free, sigma-normalised residuals of the same dot in the two frames
    of a pair, binned by how far the dot moved between them."""
    first, second, distance = [], [], []
    for a, b in pairs:
        for r in (a, b):
            r["normalised"] = ((r["measured"] - r["predicted"] - model.bias(r["predicted"], r["descriptors"]))
                               / model.sigma(r["descriptors"])[:, None])
        first.append(a["normalised"])
        second.append(b["normalised"])
        distance.append(np.linalg.norm(a["predicted"] - b["predicted"], axis=1))
    x, y, d = np.concatenate(first), np.concatenate(second), np.concatenate(distance)
    table = []
    for low, high in zip(bins[:-1], bins[1:], strict=True):
        inside = (d >= low) & (d < high)
        if inside.sum() >= 8:
            corr = float(np.mean(x[inside] * y[inside]) / np.sqrt(np.mean(x[inside] ** 2) * np.mean(y[inside] ** 2)))
            table.append({"distance_px": float(np.median(d[inside])), "correlation": corr, "count": int(inside.sum())})
    return table


def fit_length(table: list[dict]) -> float:
    """l minimising the squared misfit of exp(-d^2 / (2 l^2)) to the binned correlations."""
    d = np.array([row["distance_px"] for row in table])
    c = np.array([row["correlation"] for row in table])
    w = np.array([row["count"] for row in table], float)
    grid = np.exp(np.linspace(np.log(0.02), np.log(5.0), 400))
    misfit = [np.sum(w * (c - np.exp(-d**2 / (2 * length**2))) ** 2) for length in grid]
    return float(grid[int(np.argmin(misfit))])


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").split("\n\n")[0])
    parser.add_argument("--poses", type=int, default=150, help="pose pairs to render (2 renders each)")
    parser.add_argument("--loop-trials", type=int, default=10, help="closed-loop projected trials to draw poses from")
    parser.add_argument("--loop-poses", type=int, default=15, help="poses drawn from each closed-loop trial")
    parser.add_argument("--seed", type=int, default=2023)
    args = parser.parse_args()
    looped = loop_poses(args.loop_trials, args.loop_poses, np.random.default_rng(args.seed + 1))
    data = gather(args.poses, looped, args.seed)
    residual, predicted, descriptors = as_arrays(data["rows"])
    model = FeatureErrorModel.fit(residual, predicted, descriptors)
    table = pair_correlation(data["pairs"], model, np.array([0, 0.05, 0.1, 0.2, 0.35, 0.5, 0.75, 1.0, 1.5, 2.5]))
    model = model.with_length(fit_length(table))
    MODEL_FILE.write_text(json.dumps(model.as_json(), indent=1) + "\n")
    left = residual - model.bias(predicted, descriptors)
    normalised = left / model.sigma(descriptors)[:, None]
    summary = {
        "renders": data["renders"], "pose_pairs_lost": data["lost"], "render_and_extract_s": data["render_s"],
        "dots": len(residual), "model": model.as_json(),
        "residual_px": {"mean": residual.mean(axis=0).tolist(), "std": residual.std(axis=0).tolist(),
                        "rms": float(np.sqrt(np.mean(residual**2))), "max": float(np.abs(residual).max())},
        "after_bias_px": {"mean": left.mean(axis=0).tolist(), "std": left.std(axis=0).tolist(),
                          "rms": float(np.sqrt(np.mean(left**2)))},
        "normalised_std": normalised.std(axis=0).tolist(),
        "by_radius": binned(left, residual, descriptors[:, 0], [0, 6, 8, 10, 13, 17, 40]),
        "by_tilt_deg": binned(left, residual, np.degrees(descriptors[:, 1]), [0, 5, 10, 15, 20, 30, 60]),
        "by_off_axis_px": binned(left, residual, descriptors[:, 2], [0, 60, 120, 180, 240, 400]),
        "by_source": {source: by_source(model, [r for r in data["rows"] if r["source"] == source])
                      for source in ("wide", "loop")},
        "pair_correlation": table,
    }
    print(json.dumps({k: v for k, v in summary.items() if k not in ("pair_correlation",)}, indent=1))
    print("pair correlation", table)
    write_results("feature_error", summary,
                  note=f"{args.poses} seeded pose pairs (seed {args.seed}) of {POSES.model_dump()} and "
                       f"{len(looped)} from {args.loop_trials} closed-loop projected fast trials (seeds from "
                       f"{LOOP_FIRST_SEED}); sapien_camera defaults (640x480, supersample 2), white_blobs defaults, "
                       "reset before each frame")


def by_source(model: FeatureErrorModel, rows: list[dict]) -> dict:
    """The poses of one source: the residual's std after the bias against the model's sigma there."""
    residual, predicted, descriptors = as_arrays(rows)
    left = residual - model.bias(predicted, descriptors)
    return {"dots": len(residual), "std_after_bias_px": left.std(axis=0).tolist(),
            "model_sigma_rms_px": float(np.sqrt(np.mean(model.sigma(descriptors) ** 2)))}


def binned(left: np.ndarray, residual: np.ndarray, value: np.ndarray, edges: list[float]) -> list[dict]:
    """Per bin of `value`: the residual's mean and std before and after the bias."""
    table = []
    for low, high in zip(edges[:-1], edges[1:], strict=True):
        inside = (value >= low) & (value < high)
        if inside.sum() >= 4:
            table.append({"from": low, "to": high, "count": int(inside.sum()),
                          "mean_px": residual[inside].mean(axis=0).round(5).tolist(),
                          "std_px": residual[inside].std(axis=0).round(5).tolist(),
                          "std_after_bias_px": left[inside].std(axis=0).round(5).tolist()})
    return table


if __name__ == "__main__":
    main()
