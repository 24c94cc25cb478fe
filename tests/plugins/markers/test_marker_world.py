"""The marker target in SAPIEN: rendered corners against the ground truth (on the board, and on
the tool's plate for eye-to-hand), and the closed loop of examples/marker.yaml on the paper's
scenario."""

from __future__ import annotations

import numpy as np
import pytest
from simulator import needs_sim

from uvs_core.config import load_pipeline
from uvs_core.records import Frame
from uvs_core.resources import Resources
from uvs_core.runtime.runner import run_pipeline
from uvs_plugins.markers import Markers

pytestmark = [pytest.mark.sim, needs_sim]


def test_rendered_corners_match_the_ground_truth_at_the_paper_poses_in_the_smallest_window_that_holds_the_tag():
    from uvs_plugins.sapien_sim import SapienArm, SapienCamera
    from uvs_plugins.sapien_sim.eye_renderer import bright_box, union_corner
    from uvs_plugins.sapien_sim.geometry.scenario import PAPER_DESIRED_JOINTS, PAPER_START_JOINTS
    resources = Resources()
    arm = SapienArm(SapienArm.Config(world={"target": "marker", "marker": {"yaw_deg": 8.0}}))
    camera = SapienCamera(SapienCamera.Config(supersample=4))
    arm.connect(resources)
    camera.connect(resources)
    renderer = arm.world.renderer
    try:
        sides = []
        for q in (PAPER_DESIRED_JOINTS, PAPER_START_JOINTS):
            arm.place(q)
            extractor = Markers()
            image = camera.read().image
            sides.append(renderer.last_union_px)
            features = extractor.extract(Frame(image=image, timestamp=0.0, seq=1))
            assert features.all_valid, features.lost_reason
            errors = np.linalg.norm(features.points - arm.ground_truth().features.reshape(-1, 2), axis=1)
            assert errors.max() < 0.1
        assert renderer.full_renders == 0  # one window over the marker served every frame
        # the smallest window that holds the print: the start's tag, farther away, a smaller one
        assert sides == [240, 160]
        full = renderer.render_full()
        base = renderer._picture(renderer.base, 1, renderer.intrinsics)
        x0, y0 = union_corner(bright_box(base), renderer.intrinsics, 160)  # type: ignore[arg-type]
        window = (slice(y0, y0 + 160), slice(x0, x0 + 160))
        np.testing.assert_array_equal(image[window], full[window])  # what a full supersampled render shows there
    finally:
        camera.close()
        arm.close()
        resources.close()


def test_a_tag_whose_margin_nears_the_image_border_is_still_found():
    """A pose of a wide-distribution run (benchmarks/suites/markers.yaml, seed 28) where the tag's
    corners lie 20 px above the bottom border: OpenCV's default minDistanceToBorder lost the tag."""
    from uvs_plugins.sapien_sim import SapienArm, SapienCamera
    resources = Resources()
    arm = SapienArm(SapienArm.Config(world={"target": "marker", "marker": {"yaw_deg": 8.0}}))
    camera = SapienCamera(SapienCamera.Config(supersample=4))
    arm.connect(resources)
    camera.connect(resources)
    try:
        arm.place(np.array([-0.237989, -1.428538, 1.422226, -1.571072, -1.724928, 0.94033]))
        features = Markers().extract(Frame(image=camera.read().image, timestamp=0.0, seq=1))
        truth = arm.ground_truth().features.reshape(-1, 2)
        assert truth[:, 1].max() > 455  # near the bottom border (480 px)
        assert features.all_valid, features.lost_reason
        assert np.linalg.norm(features.points - truth, axis=1).max() < 0.1
    finally:
        camera.close()
        arm.close()
        resources.close()


def test_a_tag_on_the_tools_plate_renders_at_its_true_corners_from_the_fixed_camera(uvs_host):
    from uvs_plugins.sapien_sim import SapienArm, SapienCamera
    pipeline = load_pipeline("examples/eye_to_hand_marker.yaml", uvs_host)
    config = pipeline.config
    resources = Resources()
    arm = SapienArm(SapienArm.Config.model_validate(config.arm.model_dump(exclude={"type"})))
    camera = SapienCamera(SapienCamera.Config(supersample=4))
    arm.connect(resources)
    camera.connect(resources)
    assert arm.world.geometry.fixed_camera is not None  # the example's world: the camera on its stand
    try:
        for q in (config.task.desired.from_joints, config.task.start.joints):
            arm.place(np.asarray(q, float))
            features = Markers().extract(Frame(image=camera.read().image, timestamp=0.0, seq=1))
            assert features.all_valid, features.lost_reason
            errors = np.linalg.norm(features.points - arm.ground_truth().features.reshape(-1, 2), axis=1)
            assert errors.max() < 0.05  # measured: 0.005 at the goal, 0.014 at the start
    finally:
        camera.close()
        arm.close()
        resources.close()


@pytest.mark.slow
def test_the_marker_example_converges_on_the_paper_scenario(uvs_host, tmp_path):
    pipeline = load_pipeline("examples/marker.yaml", uvs_host,
                             [f"record.dir={tmp_path}", "record.name=marker", "record.progress=false",
                              "record.plots=false"])
    result = run_pipeline(pipeline)
    summary = result.summary
    assert result.exit_code == 0, summary["end_reason"]
    assert summary["converged"]
    assert summary["final_true_error_px"] < 0.1
    # measured: 33.7 s with one stall re-probe at 0.47 px (the dots: ~19 s, none); docs/features.md
    assert summary["time_to_converge_s"] < 45.0
