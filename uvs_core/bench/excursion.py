"""How far a run strays from the straight path (Gans, Hutchinson & Corke, "Performance tests for
visual servo control systems", IJRR 2003), and how near it comes to a joint limit.

- feature_excursion_px: the largest distance of any point's image from the straight image
  segment between where it was at the first recorded step and where the goal puts it.
- camera_translation_excursion_m: the largest distance of the camera, in the target's frame,
  from the straight segment between its start and goal positions (the camera relative to the
  target: eye-in-hand the target stands still; eye-to-hand the camera does and the target moves).
- camera_rotation_excursion_deg: the largest angle between the camera's orientation and the
  geodesic (the shortest rotation) from its start orientation to the goal's, in the same frame.
- joint_limit_margin_rad: the smallest distance of any joint from its limits over the run.

Ground-truth features and poses are used where the record has them (simulation), the measured
features otherwise; a metric the record cannot give is None.
"""

from __future__ import annotations

import math

import numpy as np

GEODESIC_SAMPLES = 201  # points on the start-to-goal rotation; the excursion is exact to ~0.5 % of its angle


def segment_distance(points: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distances (k,) of points (k, d) from the segment a-b (d,)."""
    ab = b - a
    length2 = float(ab @ ab)
    s = np.zeros(len(points)) if length2 == 0 else np.clip((points - a) @ ab / length2, 0.0, 1.0)
    return np.linalg.norm(points - (a + s[:, None] * ab), axis=1)


def feature_excursion_px(f: np.ndarray, f_star: np.ndarray) -> float | None:
    """f (k, 2N) px along the run (NaN where a point was lost), f_star (2N,)."""
    if len(f) == 0:
        return None
    worst = 0.0
    for i in range(f.shape[1] // 2):
        track = f[:, 2 * i:2 * i + 2]
        seen = track[np.all(np.isfinite(track), axis=1)]
        if len(seen):
            worst = max(worst, float(segment_distance(seen, seen[0], f_star[2 * i:2 * i + 2]).max()))
    return worst


def _rotation_log(R: np.ndarray) -> np.ndarray:
    """The rotation vector w (angle times unit axis) of R (3, 3), angle in [0, pi]. The angle is
    atan2 of the skew part's size (2 sin) and the trace (1 + 2 cos): precise at every angle, where
    arccos of the trace loses half the digits near 0 and pi."""
    skew = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])  # 2 sin(angle) axis
    twice_sin = float(np.linalg.norm(skew))
    angle = math.atan2(twice_sin, np.trace(R) - 1.0)
    if angle < 1e-12:
        return np.zeros(3)
    if np.pi - angle < 1e-6:  # near pi the skew part vanishes: the axis is the eigenvector of eigenvalue 1,
        values, vectors = np.linalg.eigh((R + R.T) / 2)
        axis = vectors[:, np.argmax(values)]
        return angle * (axis if axis @ skew >= 0 else -axis)  # turned the way what is left of the skew says
    return angle * skew / twice_sin


def _rotation_exp(w: np.ndarray) -> np.ndarray:
    angle = float(np.linalg.norm(w))
    if angle < 1e-12:
        return np.eye(3)
    k = w / angle
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


def camera_excursions(poses: np.ndarray, goal: np.ndarray) -> tuple[float, float]:
    """(translation m, rotation deg) excursions of camera poses (k, 4, 4) from the straight path
    between poses[0] and goal (4, 4), all in one frame (the target's)."""
    translation = float(segment_distance(poses[:, :3, 3], poses[0, :3, 3], goal[:3, 3]).max())
    R0 = poses[0, :3, :3]
    w = _rotation_log(R0.T @ goal[:3, :3])
    path = np.array([R0 @ _rotation_exp(s * w) for s in np.linspace(0.0, 1.0, GEODESIC_SAMPLES)])
    # angle of R from each geodesic point: acos((trace(P^T R) - 1) / 2), least over the path
    traces = np.einsum("sji,kji->ks", path, poses[:, :3, :3])
    rotation = float(np.degrees(np.arccos(np.clip((traces.max(axis=1) - 1.0) / 2.0, -1.0, 1.0))).max())
    return translation, rotation


def camera_in_target(truth: dict) -> np.ndarray:
    """The camera's pose (4, 4) in the target's frame from a truth row (a target without a
    recorded pose stands still: its frame is the world's)."""
    cam2world = np.asarray(truth["cam2world"], float)
    target = truth.get("target2world")
    return cam2world if target is None else np.linalg.solve(np.asarray(target, float), cam2world)


def joint_limit_margin_rad(q: np.ndarray, position_limits) -> float | None:
    """Least distance (rad) of joints q (k, n) from their limits (n, 2) (None: unbounded)."""
    if position_limits is None or len(q) == 0:
        return None
    limits = np.array([[np.nan if v is None else v for v in pair] for pair in position_limits], float)
    margin = np.fmin(q - limits[:, 0], limits[:, 1] - q)  # NaN (unbounded) sides drop out
    finite = margin[np.isfinite(margin)]
    return float(finite.min()) if finite.size else None


def excursion_metrics(rows: list[dict], goal: dict, summary: dict) -> dict:
    """The four metrics of a run from steps.jsonl rows, goal.json and summary.json."""
    truths: list[dict] = [r["truth"] for r in rows if r.get("truth") is not None]
    have_truth = bool(rows) and len(truths) == len(rows)
    goal_truth: dict | None = goal.get("truth") or None
    if have_truth and goal_truth is not None:
        f = np.array([t["f"] for t in truths], float)
        f_star = np.asarray(goal_truth["f"], float)
    else:
        f = np.array([r["f"] for r in rows], float) if rows else np.zeros((0, 0))
        f_star = np.asarray(goal.get("f_star", []), float)
    out = {"feature_excursion_px": feature_excursion_px(f, f_star) if f_star.size else None,
           "camera_translation_excursion_m": None, "camera_rotation_excursion_deg": None}
    if have_truth and goal_truth is not None:
        poses = np.array([camera_in_target(t) for t in truths])
        out["camera_translation_excursion_m"], out["camera_rotation_excursion_deg"] = camera_excursions(
            poses, camera_in_target(goal_truth))
    limits = (summary.get("safety_limits") or {}).get("position_rad")
    out["joint_limit_margin_rad"] = joint_limit_margin_rad(np.array([r["q"] for r in rows], float), limits) \
        if rows else None
    return out
