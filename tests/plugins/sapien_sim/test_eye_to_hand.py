"""Eye-to-hand: the fixed camera's ground truth, its start distribution, the canonical task poses
(each start checked against its goal) and a short closed loop on the projection backend."""

from __future__ import annotations

import json
import math
import re

import numpy as np
import pytest
from checkout import ROOT

from uvs_core.config import load_pipeline
from uvs_core.runtime.runner import run_pipeline
from uvs_plugins.sapien_sim.geometry.camera_spec import DEFAULT_INTRINSICS, Intrinsics
from uvs_plugins.sapien_sim.geometry.canonical import canonical_tasks, task_joints
from uvs_plugins.sapien_sim.geometry.eye_to_hand import (
    DESIRED_SEED,
    EYE_TO_HAND_DESIRED_JOINTS,
    EYE_TO_HAND_START_JOINTS,
    EYE_TO_HAND_WORLD,
    derive_eye_to_hand_joints,
)
from uvs_plugins.sapien_sim.geometry.ik import body_pose_error
from uvs_plugins.sapien_sim.geometry.scenario import StartDistribution, facing_angle_deg, random_start
from uvs_plugins.sapien_sim.geometry.world_config import WorldConfig, WorldGeometry

GEOMETRY = WorldGeometry(EYE_TO_HAND_WORLD)
TRUTH = GEOMETRY.truth_model(DEFAULT_INTRINSICS)


def test_the_fixed_camera_jacobian_is_the_derivative_of_the_projections():
    q, eps = EYE_TO_HAND_START_JOINTS, 1e-6
    numeric = np.column_stack([(TRUTH.features(q + eps * e) - TRUTH.features(q - eps * e)) / (2 * eps)
                               for e in np.eye(6)])
    assert np.abs(TRUTH.jacobian(q) - numeric).max() < 1e-5 * np.abs(numeric).max()
    assert np.allclose(TRUTH.cam2world(q), GEOMETRY.fixed_camera)  # the camera does not move with q


def test_the_goal_image_is_the_eye_in_hand_goal_image():
    assert np.allclose(TRUTH.features(EYE_TO_HAND_DESIRED_JOINTS), [260, 180, 260, 300, 380, 300, 380, 180], atol=1e-3)
    assert facing_angle_deg(TRUTH, EYE_TO_HAND_DESIRED_JOINTS) == pytest.approx(0.0, abs=1e-3)  # 6-decimal joints


def test_scenario_constants_are_what_the_derivation_gives():
    desired, start = derive_eye_to_hand_joints()
    assert np.allclose(desired, EYE_TO_HAND_DESIRED_JOINTS, atol=1e-6)
    assert np.allclose(start, EYE_TO_HAND_START_JOINTS, atol=1e-6)


def test_random_starts_keep_the_plate_in_view_and_facing_the_camera():
    distribution = StartDistribution(tilt_deg=15, facing_deg=30)
    rng, stats = np.random.default_rng(3), {}
    for _ in range(5):
        q = random_start(GEOMETRY, TRUTH, rng, EYE_TO_HAND_DESIRED_JOINTS, distribution, stats=stats)
        assert TRUTH.inside_image(q, distribution.margin_px)
        assert facing_angle_deg(TRUTH, q) <= 30
        distance = (TRUTH.target2world(q)[:3, 3] - GEOMETRY.fixed_camera[:3, 3]) @ GEOMETRY.fixed_camera[:3, 2]
        assert 0.6 - 0.06 <= distance <= 0.85 + 0.06  # along the axis, give or take the tilt and shift


def relative(truth, q):
    """The camera's pose in the target's frame at q."""
    return np.linalg.solve(truth.target2world(q), truth.cam2world(q))


@pytest.mark.parametrize("mount", ["hand", "fixed"])
@pytest.mark.parametrize("task", canonical_tasks(), ids=lambda task: task.name)
def test_each_canonical_start_is_its_displacement_from_the_goal(task, mount):
    geometry = WorldGeometry(task.world_config(mount))
    focal = task.focal_px or DEFAULT_INTRINSICS.fx
    truth = geometry.truth_model(Intrinsics(DEFAULT_INTRINSICS.width, DEFAULT_INTRINSICS.height, focal, focal))
    seed = DESIRED_SEED if mount == "fixed" else np.array([-0.3, -1.5, 2.3, -2.4, -1.57, -0.3])
    desired, start = task_joints(geometry, task, seed)
    goal, begin = relative(truth, desired), relative(truth, start)
    # the goal: the target's centre on the optical axis at the task's distance
    assert np.allclose(np.linalg.inv(goal)[:3, 3], [0, 0, task.goal_distance_m], atol=1e-9)
    assert np.allclose(body_pose_error(goal @ task.offset, begin), 0, atol=1e-8)
    assert truth.inside_image(start, 0) and truth.inside_image(desired, 0)


def test_canonical_suite_holds_the_generated_joints():
    text = (ROOT / "benchmarks/suites/canonical.yaml").read_text()
    names = re.findall(r"- name: (\w+)_(hand|fixed) ", text)
    assert ("rot_z_180", "fixed") in names and ("corke_large", "hand") in names and len(names) == 18
    geometry = WorldGeometry(WorldConfig(camera_mount="fixed"))
    task = next(t for t in canonical_tasks() if t.name == "general")
    desired, start = task_joints(geometry, task, DESIRED_SEED)
    block = text.split("- name: general_fixed")[1].split("- name:")[0]
    written = [np.array(eval(m)) for m in re.findall(r"=(\[[^\]]+\])", block)]  # noqa: S307 - our own file
    assert np.allclose(written[0], desired, atol=1e-6) and np.allclose(written[1], start, atol=1e-6)


def test_eye_to_hand_closed_loop_converges_on_the_projection_backend(uvs_host, tmp_path):
    overrides = ["arm.type=projected_arm", "camera.type=projected_camera", "features.type=projected_points",
                 "arm.world.camera_mount=fixed", f"record.dir={tmp_path}", "record.name=e2h",
                 "record.progress=false", "record.plots=false"]
    result = run_pipeline(load_pipeline(str(ROOT / "examples/eye_to_hand.yaml"), uvs_host, overrides))
    summary = result.summary
    assert result.exit_code == 0, summary["end_reason"]
    assert summary["final_true_error_px"] < 0.1
    assert not summary.get("reprobes")
    assert math.isfinite(summary["time_to_converge_s"])
    last = json.loads((tmp_path / "e2h" / "steps.jsonl").read_text().splitlines()[-1])["truth"]
    # the plate, relative to the camera: 0.1 px in the image is about a millimetre along the
    # directions the plate shows weakly (docs/eye-to-hand.md)
    assert "target2world" in last and last["translation_error_mm"] < 2.0


# A start of the eye-to-hand distribution (benchmarks/suites/eye_to_hand.yaml, seed 41) from which
# the wrist passes its singularity on the way and the plain blend stalls a few pixels out.
WRIST_FLIP_START = "[-0.158187, -1.127077, 2.115609, -0.153556, -0.342604, 3.900616]"


def test_blend_mismatch_converges_where_the_plain_blend_stalls_with_the_wrist_flipped(uvs_host, tmp_path):
    base = ["arm.type=projected_arm", "camera.type=projected_camera", "features.type=projected_points",
            "arm.world.camera_mount=fixed", f"task.start.joints={WRIST_FLIP_START}", "task.max_steps=1500",
            f"record.dir={tmp_path}", "record.progress=false", "record.plots=false", "record.rows=memory"]
    example = run_pipeline(load_pipeline(str(ROOT / "examples/eye_to_hand.yaml"), uvs_host, [*base, "record.name=a"]))
    assert example.exit_code == 0, example.summary["end_reason"]
    plain = run_pipeline(load_pipeline(str(ROOT / "examples/eye_to_hand.yaml"), uvs_host,
                                       [*base, "record.name=b", "controller.blend_mismatch=null"]))
    assert plain.exit_code != 0 and plain.summary["final_error_px"] > 1.0  # the crawl, not a near miss
    goal_q5 = -0.64154  # examples/eye_to_hand.yaml's task.desired.from_joints[4]
    assert plain.steps[-1]["q"][4] > 0 > goal_q5  # ended with the wrist flipped
