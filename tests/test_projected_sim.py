"""The projection backend (plugins/projected_sim): its geometry against the ground-truth model
sapien_arm scores with, its drives against the fit of sapien_arm's, the error model's draws
against its fitted statistics, and a closed loop. No SAPIEN."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from uvs_core.config import load_pipeline
from uvs_core.context import context_for
from uvs_core.jacobian import least_squares_jacobian, relative_error
from uvs_core.replay import increment_from_row
from uvs_core.resources import Resources
from uvs_core.runtime.runner import run_pipeline
from uvs_plugins.projected_sim import ProjectedArm, ProjectedCamera, ProjectedPoints, frame_codec
from uvs_plugins.projected_sim.drive import DriveModel, load_drive_model
from uvs_plugins.projected_sim.error_model import FeatureErrorModel, NoiseField
from uvs_plugins.projected_sim.optics import dot_images
from uvs_plugins.sapien_sim.geometry.camera_spec import DEFAULT_INTRINSICS
from uvs_plugins.sapien_sim.geometry.disc_image import disc_images, plane_axes
from uvs_plugins.sapien_sim.geometry.scenario import PAPER_DESIRED_JOINTS, PAPER_START_JOINTS, scenario_truth
from uvs_plugins.sapien_sim.geometry.world_config import WorldConfig

ROOT = Path(__file__).resolve().parent.parent
EXAMPLE = ROOT / "examples" / "four_dots_fast_projected.yaml"


@pytest.fixture
def connected():
    resources = Resources()
    arm, camera = ProjectedArm(), ProjectedCamera()
    arm.connect(resources)
    camera.connect(resources)
    yield arm, camera
    camera.close()
    arm.close()
    resources.close()


def polygon_centroid(C, n, r, K, sides=200_000):
    """Area centroid and extent of the projected rim sampled at `sides` points (Green's formula)."""
    a, b = (np.array(axis) for axis in plane_axes(*n))
    theta = np.linspace(0, 2 * np.pi, sides, endpoint=False)
    rim = C + r * (np.cos(theta)[:, None] * a + np.sin(theta)[:, None] * b)
    u, v = K.fx * rim[:, 0] / rim[:, 2] + K.cx, K.fy * rim[:, 1] / rim[:, 2] + K.cy
    u1, v1 = np.roll(u, -1), np.roll(v, -1)
    cross = u * v1 - u1 * v
    area = cross.sum() / 2
    return np.array([((u + u1) * cross).sum(), ((v + v1) * cross).sum()]) / (6 * area), \
        np.array([u.min(), v.min(), u.max(), v.max()]), np.sqrt(abs(area) / np.pi)


@pytest.mark.parametrize("seed", range(5))
def test_the_disc_centroid_is_the_area_centroid_of_the_projected_rim(seed):
    rng = np.random.default_rng(seed)
    C = np.array([*rng.uniform(-0.15, 0.15, 2), rng.uniform(0.3, 1.0)])
    n = rng.normal(size=3) + [0, 0, -3]
    n /= np.linalg.norm(n)
    r = rng.uniform(0.005, 0.03)
    images = disc_images(C[None], n[None], np.array([r]), DEFAULT_INTRINSICS)
    centroid, box, radius = polygon_centroid(C, n, r, DEFAULT_INTRINSICS)
    np.testing.assert_allclose(images.centroid[0], centroid, atol=1e-8)
    np.testing.assert_allclose(images.box[0], box, atol=1e-6)  # the sampled rim falls a hair inside
    assert images.radius_px[0] == pytest.approx(radius, rel=1e-8)
    centre = DEFAULT_INTRINSICS.matrix @ C
    assert np.linalg.norm(images.centroid[0] - centre[:2] / centre[2]) > 1e-4  # not the centre's projection


def test_a_vanishing_disc_lands_on_the_truth_models_projection():
    geometry, truth = scenario_truth()
    for q in (PAPER_DESIRED_JOINTS, PAPER_START_JOINTS):
        T = truth.cam2world(q)
        centers = (truth.target.centers_world - T[:3, 3]) @ T[:3, :3]
        normals = np.tile(T[:3, :3].T @ geometry.board_pose[:3, 2], (4, 1))
        tiny = disc_images(centers, normals, np.full(4, 1e-9), truth.intrinsics)
        np.testing.assert_allclose(tiny.centroid.reshape(-1), truth.features(q), atol=1e-9)


def test_ground_truth_is_the_sapien_truth_model_at_the_held_joints(connected):
    arm, _ = connected
    _, truth = scenario_truth()
    arm.place(PAPER_START_JOINTS)
    arm.send_velocity(np.array([0.2, -0.1, 0.3, 0.1, -0.2, 0.4]))
    arm.advance(0.1)
    gt = arm.ground_truth()
    q = gt.extra["q"]
    assert np.array_equal(q, q.astype(np.float32).astype(np.float64))  # held in float32, as PhysX holds it
    cam2world, features, jacobian, points = truth.evaluate(q)
    np.testing.assert_allclose(gt.cam2world, cam2world, atol=1e-12)
    np.testing.assert_allclose(gt.features, features, atol=1e-9)
    np.testing.assert_allclose(gt.jacobian, jacobian, atol=1e-9)
    np.testing.assert_allclose(arm.true_jacobian(q), jacobian, atol=1e-9)
    assert gt.extra["sim_time"] == pytest.approx(0.1)


def test_the_drives_reproduce_the_fitted_model_and_track_the_command():
    world = WorldConfig()
    model = load_drive_model(world)
    from uvs_plugins.sapien_sim.geometry.world_config import WorldGeometry
    chain = WorldGeometry(world).chain
    drive = DriveModel(model, chain.lower, chain.upper, 1 / world.physics_rate_hz)
    drive.place(PAPER_DESIRED_JOINTS)
    u = np.full(6, 1.0)
    drive.step(u)
    # the first step lags by B u dt (a1 e and a2 e_prev are 0 at rest), as fitted to sapien_arm
    expected = np.asarray(model["B"]) @ u * drive.dt
    np.testing.assert_allclose(drive.q - drive.reference, expected, atol=1e-7)
    for _ in range(50):
        drive.step(u)
    np.testing.assert_allclose(drive.q_dot, u, atol=1e-3)
    np.testing.assert_allclose(drive.q, PAPER_DESIRED_JOINTS + 51 * u * drive.dt, atol=1e-6)


@pytest.mark.parametrize("start", ["middle", "near_limits"])
def test_a_control_period_stepped_at_once_is_the_steps_one_by_one(start):
    """drive.step(u, count) computes the period's reference and feed-forward at once: bit for bit
    what count single steps give, with commands that change (jolts) and joints that reach their
    limits within a period (joint 1 from 0.02 rad inside its upper limit at 3 rad/s)."""
    world = WorldConfig()
    model = load_drive_model(world)
    from uvs_plugins.sapien_sim.geometry.world_config import WorldGeometry
    chain = WorldGeometry(world).chain
    at_once, one_by_one = (DriveModel(model, chain.lower, chain.upper, 1 / world.physics_rate_hz) for _ in range(2))
    q0 = np.array(PAPER_DESIRED_JOINTS, float)
    if start == "near_limits":
        q0[0], q0[1] = chain.upper[0] - 0.02, chain.lower[1] + 0.01
    for drive in (at_once, one_by_one):
        drive.place(q0)
    rng, reached_limit = np.random.default_rng(4), False
    for period in range(30):
        u = rng.uniform(-1.0, 1.0, 6)
        u[0], u[1] = (3.0, -2.0) if start == "near_limits" and period < 10 else (u[0], u[1])
        at_once.step(u, 10)
        for _ in range(10):
            one_by_one.step(u)
        for name in ("q", "q_dot", "reference", "error", "error_before", "feed_forward"):
            assert np.array_equal(getattr(at_once, name), getattr(one_by_one, name)), (period, name)
        reached_limit |= bool(at_once.reference[0] == chain.upper[0] and at_once.feed_forward[0] == 0.0)
    assert reached_limit == (start == "near_limits")


def test_the_drive_model_refuses_other_physics():
    from uvs_core.errors import ConfigError
    with pytest.raises(ConfigError, match=r"arm\.world\.physics_rate_hz"):
        load_drive_model(WorldConfig(physics_rate_hz=1000.0))


def test_the_fitted_model_matches_its_committed_fit():
    fit = json.loads((ROOT / "benchmarks" / "results" / "feature_error.json").read_text())["results"]["model"]
    assert FeatureErrorModel.load().as_json() == fit


def test_error_draws_reproduce_the_fitted_statistics():
    """Over many runs' fields, the error at a dot has the fitted bias as mean and sigma as std,
    and two positions d px apart correlate as exp(-d^2 / 2 l^2)."""
    model = FeatureErrorModel.load()
    rng = np.random.default_rng(3)
    runs, points = 4000, np.array([[200.3, 150.7]])
    descriptors = np.array([[9.0, np.radians(12.0), np.hypot(200.3 - 320, 150.7 - 240)]])
    sigma = model.sigma(descriptors)[0]
    bias = model.bias(points, descriptors)[0]
    here, there = [], []
    d = model.length_px
    for _ in range(runs):
        field = NoiseField(rng, 1, model.length_px)
        here.append(bias + sigma * field(points)[0])
        there.append(field(points + [d, 0])[0])
    here, there = np.array(here), np.array(there)
    np.testing.assert_allclose(here.mean(axis=0), bias, atol=4 * sigma / np.sqrt(runs))
    np.testing.assert_allclose(here.std(axis=0), sigma, rtol=0.05)
    corr = np.mean((here - bias) / sigma * there, axis=0)
    np.testing.assert_allclose(corr, np.exp(-0.5), atol=0.05)


def test_a_camera_at_rest_repeats_its_image_and_a_moving_one_does_not(connected):
    arm, camera = connected
    camera.start_run(context_for("camera", seed=5))
    arm.place(PAPER_DESIRED_JOINTS)
    first, again = camera.read(), camera.read()
    assert first.image.shape == (480, 640) and first.seq + 1 == again.seq
    assert np.array_equal(first.image, again.image)
    arm.send_velocity(np.full(6, 0.01))
    arm.advance(0.02)
    assert not np.array_equal(camera.read().image, first.image)
    features = ProjectedPoints().extract(first)
    assert features.all_valid and features.frame_seq == first.seq
    exact = dot_images(arm.world.truth, arm.world.joint_positions()).centroid
    assert 0 < np.abs(features.points - dot_images(arm.world.truth, PAPER_DESIRED_JOINTS.astype(np.float32)
                                                   .astype(np.float64)).centroid).max() < 0.1
    assert exact.shape == (4, 2)


def test_the_seed_fixes_the_error_draws(connected):
    arm, camera = connected
    arm.place(PAPER_DESIRED_JOINTS)
    images = []
    for seed in (1, 1, 2):
        camera.start_run(context_for("camera", seed=seed))
        images.append(camera.read().image)
    assert np.array_equal(images[0], images[1]) and not np.array_equal(images[0], images[2])


def test_a_dot_cut_by_the_border_is_lost_with_a_reason(connected):
    arm, camera = connected
    arm.place(PAPER_DESIRED_JOINTS)
    q = PAPER_DESIRED_JOINTS.copy()
    for _ in range(200):  # turn the wrist until a dot reaches the border
        q[5] += 0.01
        q[3] += 0.005
        f, valid, reason = camera.measure(q)
        if not valid.all():
            break
    assert not valid.all() and "touches the image border" in reason
    lost = np.flatnonzero(~valid)
    assert np.all(np.isnan(f.reshape(-1, 2)[lost])) and f"dot {lost[0] + 1}" in reason


def test_frames_whose_pixels_were_painted_lose_every_point_with_the_reason():
    from uvs_core.records import Frame
    image = frame_codec.encode(np.arange(8.0), np.ones(4, bool), None, 640, 480)
    f, valid, reason = frame_codec.decode(image)
    assert np.array_equal(f, np.arange(8.0)) and valid.all() and reason is None
    painted = image.copy()
    painted[0, :4] = 17
    features = ProjectedPoints().extract(Frame(image=painted, timestamp=0.0, seq=1))
    assert not features.valid.any() and np.isnan(features.f).all()
    assert features.lost_reason is not None and "camera faults that paint pixels" in features.lost_reason


def test_the_fitted_error_needs_the_supersample_it_was_fitted_to():
    with pytest.raises(ValueError, match="supersample 2"):
        ProjectedCamera.Config(supersample=1)
    assert ProjectedCamera.Config(supersample=1, error_model="none").supersample == 1


@pytest.mark.slow
def test_the_fast_example_converges_on_the_projection_backend(uvs_host, tmp_path):
    pipeline = load_pipeline(EXAMPLE, uvs_host, [f"record.dir={tmp_path}", "record.name=projected",
                                                 "record.progress=false", "record.plots=false"])
    result = run_pipeline(pipeline)
    summary = result.summary
    assert result.exit_code == 0, summary["end_reason"]
    assert summary["converged"] and summary["reprobes"] == []
    assert summary["final_true_error_px"] < 0.1
    assert summary["time_to_converge_s"] < 25.0  # the rendered example: ~19 s (tests/test_closed_loop.py)
    rows = [json.loads(line) for line in (tmp_path / "projected" / "steps.jsonl").read_text().splitlines()]
    errors = sorted(row["truth"]["J_hat_error"] for row in rows)
    assert errors[len(errors) // 2] < 0.15


@pytest.mark.parametrize("suite", sorted((ROOT / "benchmarks" / "suites").glob("*.yaml")), ids=lambda p: p.stem)
def test_world_projected_puts_every_built_in_suite_on_the_projection_backend(uvs_host, tmp_path, suite):
    """`world: projected` validates every (variant, scenario) pipeline of the suite with the
    projection backend's stages in place of the SAPIEN ones."""
    from uvs_core.bench.suite import load_suite
    text = suite.read_text()
    if "\nworld: projected\n" not in text:  # suites already on the projection backend stay as they are
        text = text.replace("\nname:", "\nworld: projected\nname:", 1)
    # the copy's relative paths (../../examples/...) lead to the checkout's files through a link
    (tmp_path / "examples").symlink_to(ROOT / "examples", target_is_directory=True)
    copy = tmp_path / "benchmarks" / "suites" / suite.name
    copy.parent.mkdir(parents=True)
    copy.write_text(text)
    loaded = load_suite(copy, uvs_host)
    assert loaded.pipelines
    for pipeline in loaded.pipelines.values():
        names = tuple(pipeline.stage_classes[block].name for block in ("arm", "camera", "features"))
        assert names == ("projected_arm", "projected_camera", "projected_points")


def test_the_goal_jacobian_is_probed_by_central_differences(uvs_host, tmp_path):
    """Each joint moves by +step and by -step: the curvature of the image map cancels, so J* at
    a 0.02 rad step is ten times closer to the true J than the one-sided difference of the same
    + moves. (Without measurement error; the larger step keeps the measurement error of the
    weakest directions small, where a 0.01 rad one-sided probe could drop one.)"""
    pipeline = load_pipeline(EXAMPLE, uvs_host, [f"record.dir={tmp_path}", "record.name=goal", "task.max_steps=1",
                                                 "record.progress=false", "record.plots=false",
                                                 "camera.error_model=none", "task.goal_probe_step_rad=0.02"])
    run_pipeline(pipeline)
    goal = json.loads((tmp_path / "goal" / "goal.json").read_text())
    probes = [increment_from_row(row) for row in goal["goal_probes"]]
    moves = np.array([p.dq for p in probes])
    assert moves == pytest.approx(np.repeat(np.eye(6), 2, axis=0) * np.tile([0.02, -0.02], 6)[:, None], abs=1e-6)
    J = np.array(goal["truth"]["J"])
    one_sided = least_squares_jacobian(8, 6, probes[::2], "the + moves")
    central_error = relative_error(np.array(goal["goal_jacobian"]), J)
    one_sided_error = relative_error(one_sided, J)
    assert central_error < 1e-3 and central_error < one_sided_error / 10
